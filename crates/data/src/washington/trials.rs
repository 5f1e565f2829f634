//! `testinstance_ids.txt`: the 10 leave-one-instance-out trials of Washington RGB-D's category
//! recognition protocol (Lai et al. 2011). Each trial starts with a header line matching
//! `^\*{6}([^*]+)\*{6}` (e.g. `******Trial 1******`, read case-insensitively, so the trial is
//! named `trial 1`), followed by one test instance per category (`apple_3`, ...). Every other
//! instance of the loaded data is in that trial's training side.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::{Path, PathBuf};

use crate::error::{DataError, Result};
use crate::sample::{MaterialDataset, Split};

use super::TRIALS_FILE;

/// One trial: its name and its test instances with the line each was read from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Trial {
    pub name: String,
    pub instances: Vec<(String, usize)>,
}

/// The first `testinstance_ids.txt` found in `root`, in `data_dir`, or beside `data_dir`.
pub fn find(root: &Path, data_dir: &Path) -> Option<PathBuf> {
    let mut places = vec![root.join(TRIALS_FILE), data_dir.join(TRIALS_FILE)];
    if let Some(p) = data_dir.parent() {
        places.push(p.join(TRIALS_FILE));
    }
    places.into_iter().find(|p| p.is_file())
}

/// The header regex `^\*{6}([^*]+)\*{6}` without a regex engine: exactly six stars, a name with
/// no star, six stars (anything may follow).
fn header_name(line: &str) -> Option<&str> {
    let rest = line.strip_prefix("******")?;
    let end = rest.find('*')?;
    let (name, tail) = rest.split_at(end);
    (!name.is_empty() && tail.starts_with("******")).then_some(name)
}

/// `<category>_<n>` → category.
pub fn instance_category(instance: &str) -> Option<&str> {
    let (cat, n) = instance.rsplit_once('_')?;
    let ok = !cat.is_empty() && !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit());
    ok.then_some(cat)
}

/// Parses a trial list. Errors name the file and line: text before the first header, a line that
/// starts with `*` but is no header, a name that is not `<category>_<n>`, a repeated trial name or
/// instance, or a trial without instances.
pub fn parse(path: &Path) -> Result<Vec<Trial>> {
    let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
    let mut trials: Vec<Trial> = Vec::new();
    for (n, raw) in text.lines().enumerate() {
        let line = raw.trim();
        let at = |msg: String| DataError::parse(path, format!("line {}: {msg}", n + 1));
        if line.is_empty() {
            continue;
        }
        if let Some(name) = header_name(line) {
            let name = name.trim().to_lowercase();
            if trials.iter().any(|t| t.name == name) {
                return Err(at(format!("trial `{name}` appears twice")));
            }
            if let Some(prev) = trials.last().filter(|t| t.instances.is_empty()) {
                return Err(at(format!("trial `{}` has no instances", prev.name)));
            }
            trials.push(Trial { name, instances: Vec::new() });
            continue;
        }
        if line.starts_with('*') {
            return Err(at(format!("`{line}` is not a trial header like `******trial 1******`")));
        }
        let Some(trial) = trials.last_mut() else {
            return Err(at(format!("`{line}` comes before the first trial header")));
        };
        if instance_category(line).is_none() {
            return Err(at(format!("`{line}` is not an instance name like `apple_3`")));
        }
        if trial.instances.iter().any(|(i, _)| i == line) {
            return Err(at(format!("instance `{line}` listed twice in `{}`", trial.name)));
        }
        trial.instances.push((line.to_string(), n + 1));
    }
    match trials.last() {
        None => Err(DataError::parse(path, "no trial headers (`******trial 1******`)")),
        Some(t) if t.instances.is_empty() => {
            Err(DataError::parse(path, format!("trial `{}` has no instances", t.name)))
        }
        Some(_) => Ok(trials),
    }
}

/// Turns trials into splits over `ds`: test = samples of the trial's instances, train = the rest.
///
/// An instance of a category that is absent from the data (a partial download) is ignored; one of
/// a present category whose instance folder does not exist is an error naming the file and line.
pub fn splits(
    ds: &MaterialDataset,
    trials: &[Trial],
    path: &Path,
    categories: &BTreeMap<String, usize>,
    instance_folders: &HashSet<String>,
) -> Result<Vec<Split>> {
    let mut by_instance: HashMap<&str, Vec<usize>> = HashMap::new();
    for (i, s) in ds.samples.iter().enumerate() {
        if let Some(inst) = &s.instance {
            by_instance.entry(inst.as_str()).or_default().push(i);
        }
    }
    trials
        .iter()
        .map(|t| {
            let mut test = Vec::new();
            for (inst, line) in &t.instances {
                let cat = instance_category(inst).unwrap_or_default();
                if !categories.contains_key(cat) {
                    continue;
                }
                if !instance_folders.contains(inst) {
                    return Err(DataError::parse(
                        path,
                        format!("line {line}: instance `{inst}` has no folder {cat}/{inst}/ in the data"),
                    ));
                }
                test.extend(by_instance.get(inst.as_str()).into_iter().flatten().copied());
            }
            test.sort_unstable();
            let train = (0..ds.samples.len()).filter(|i| test.binary_search(i).is_err()).collect();
            Ok(Split { name: t.name.clone(), train, validate: Vec::new(), test })
        })
        .collect()
}
