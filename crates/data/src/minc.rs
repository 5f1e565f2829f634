//! MINC-2500 (Bell et al., CVPR 2015), read as published (docs/datasets.md):
//! `categories.txt` (line order = label order, never assumed alphabetical), `images/<cat>/*.jpg`
//! (362×362 patches) and five split triples `labels/{train,validate,test}{1..5}.txt`, each line a
//! relative path such as `images/brick/brick_001968.jpg`.
//!
//! Error or skip: a missing or empty `categories.txt`, a listed category without a folder or
//! without any JPEG, a missing split file, a split line that names a category not in
//! `categories.txt` or a file that does not exist, a path listed twice in one split triple: errors
//! naming the file (and line). Skipped and counted: images of categories the material map drops,
//! non-JPEG files among the images, folders in `images/` that `categories.txt` does not list.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use crate::dirscan;
use crate::error::{DataError, Result};
use crate::sample::{MaterialDataset, MaterialSample, Split};
use crate::taxonomy::MaterialMap;

/// MINC-2500 publishes five random 85:5:10 splits.
pub const NUM_SPLITS: usize = 5;
/// The three parts of a split triple, as the files are named.
pub const PARTS: [&str; 3] = ["train", "validate", "test"];

/// A loaded MINC-2500 folder.
#[derive(Debug, Clone)]
pub struct Minc {
    pub dataset: MaterialDataset,
    /// `categories.txt` in file order (index = MINC's own label).
    pub categories: Vec<String>,
    /// Images found per category, mapped or not.
    pub category_counts: BTreeMap<String, usize>,
    /// Splits `1..=5`; entries of dropped categories are left out.
    pub splits: Vec<Split>,
}

/// Reads `categories.txt`: one name per line, blank lines ignored, no duplicates.
pub fn read_categories(path: &Path) -> Result<Vec<String>> {
    let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
    let mut cats: Vec<String> = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let name = line.trim();
        if name.is_empty() {
            continue;
        }
        if name.contains(['/', '\\']) || name.contains(char::is_whitespace) {
            return Err(DataError::parse(path, format!("line {}: `{name}` is not a category name", n + 1)));
        }
        if cats.iter().any(|c| c == name) {
            return Err(DataError::parse(path, format!("line {}: category `{name}` listed twice", n + 1)));
        }
        cats.push(name.to_string());
    }
    if cats.is_empty() {
        return Err(DataError::parse(path, "no categories listed"));
    }
    Ok(cats)
}

/// Loads a MINC-2500 root folder, mapping categories through `map`.
pub fn load(root: &Path, map: &MaterialMap) -> Result<Minc> {
    let categories = read_categories(&root.join("categories.txt"))?;
    let mut ds = MaterialDataset { format: "minc".into(), root: root.to_path_buf(), ..Default::default() };
    let mut category_counts = BTreeMap::new();
    // relative path `images/<cat>/<file>` -> sample index (None for a dropped category)
    let mut known: HashMap<String, Option<usize>> = HashMap::new();
    let images = root.join("images");
    for cat in &categories {
        let dir = images.join(cat);
        let mut n = 0usize;
        let material = map.material(cat);
        for e in dirscan::list(&dir)? {
            if e.is_dir || !matches!(e.extension().as_str(), "jpg" | "jpeg") {
                let what = if e.is_dir { "sub-folder".to_string() } else { dirscan::kind(&e) };
                *ds.skipped.entry(format!("not a JPEG in images/<category>/ ({what})")).or_insert(0) += 1;
                continue;
            }
            n += 1;
            let idx = material.map(|material| {
                ds.samples.push(MaterialSample {
                    rgb: e.path.clone(),
                    depth: None,
                    mask: None,
                    loc: None,
                    category: cat.clone(),
                    instance: None,
                    video: None,
                    frame: None,
                    material,
                });
                ds.samples.len() - 1
            });
            known.insert(format!("images/{cat}/{}", e.name), idx);
        }
        if n == 0 {
            return Err(DataError::format(&dir, format!("category `{cat}` has no .jpg images")));
        }
        if material.is_none() {
            *ds.skipped.entry(format!("unmapped category: {cat}")).or_insert(0) += n;
        }
        category_counts.insert(cat.clone(), n);
    }
    for e in dirscan::list(&images)? {
        if e.is_dir && !categories.contains(&e.name) {
            let n = dirscan::list(&e.path)?.len();
            *ds.skipped.entry(format!("folder not in categories.txt: images/{}", e.name)).or_insert(0) += n;
        }
    }
    if ds.samples.is_empty() {
        return Err(DataError::format(
            root,
            format!("the material map maps none of the {} categories of categories.txt", categories.len()),
        ));
    }
    let splits = (1..=NUM_SPLITS).map(|k| read_split(root, k, &categories, &known)).collect::<Result<_>>()?;
    Ok(Minc { dataset: ds, categories, category_counts, splits })
}

/// The path of one split file, e.g. `labels/validate3.txt`.
pub fn split_file(root: &Path, part: &str, k: usize) -> PathBuf {
    root.join("labels").join(format!("{part}{k}.txt"))
}

fn read_split(
    root: &Path,
    k: usize,
    categories: &[String],
    known: &HashMap<String, Option<usize>>,
) -> Result<Split> {
    let mut split = Split { name: k.to_string(), ..Default::default() };
    let mut seen: HashMap<&str, (&'static str, usize)> = HashMap::new();
    for part in PARTS {
        let path = split_file(root, part, k);
        let text = std::fs::read_to_string(&path).map_err(|e| DataError::io(&path, e))?;
        let mut out = Vec::new();
        let mut lines = 0usize;
        for (n, line) in text.lines().enumerate() {
            let rel = line.trim();
            if rel.is_empty() {
                continue;
            }
            lines += 1;
            let at = |msg: String| DataError::parse(&path, format!("line {}: {msg}", n + 1));
            let mut comps = rel.split('/');
            let (Some("images"), Some(cat), Some(_), None) =
                (comps.next(), comps.next(), comps.next(), comps.next())
            else {
                return Err(at(format!("`{rel}` is not of the form images/<category>/<file>.jpg")));
            };
            if !categories.iter().any(|c| c == cat) {
                return Err(at(format!("category `{cat}` of `{rel}` is not in categories.txt")));
            }
            let Some((key, idx)) = known.get_key_value(rel) else {
                return Err(at(format!("`{rel}` does not exist")));
            };
            if let Some((other, line)) = seen.insert(key.as_str(), (part, n + 1)) {
                return Err(at(format!("`{rel}` is already listed in {other}{k}.txt line {line}")));
            }
            out.extend(*idx);
        }
        if lines == 0 {
            return Err(DataError::parse(&path, "empty split file"));
        }
        match part {
            "train" => split.train = out,
            "validate" => split.validate = out,
            _ => split.test = out,
        }
    }
    Ok(split)
}
