//! Layered TOML config files: a variant is a small overlay that names its base with
//! `extends = "base.toml"` (relative to the overlay), and a command line adds
//! `--set section.key=value` overrides on top (docs/configs.md).
//!
//! Merging is key by key: a table in the overlay merges into the base's table of the same name,
//! any other value (arrays included) replaces the base's. Overrides apply after every file. A file
//! without `extends` and without overrides is parsed straight from its text, so parse errors keep
//! their line and column.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use toml::{Table, Value};

/// A config file that could not be read, merged or deserialised: the file (the overlay for a
/// layered file, `--set` for a bad override) and the problem. Each config type's loader puts it
/// into its own crate's error.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct ConfigError {
    pub path: PathBuf,
    pub message: String,
}

impl ConfigError {
    fn new(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        ConfigError { path: path.as_ref().to_path_buf(), message: message.into() }
    }
}

type Result<T, E = ConfigError> = std::result::Result<T, E>;

/// The key that names an overlay's base file.
pub const EXTENDS: &str = "extends";

/// Bases deeper than this are taken for a cycle.
const MAX_DEPTH: usize = 16;

/// `--set` overrides: dotted keys with TOML values, in the order given.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides(Vec<(Vec<String>, Value)>);

impl Overrides {
    /// Parses `section.key=value` items. The value is TOML (`8`, `0.5`, `true`, `"rgb"`,
    /// `[1, 2]`); a bare word that is not TOML is taken as a string, so `--set model.arch=rgb`
    /// works unquoted.
    pub fn parse<S: AsRef<str>>(items: &[S]) -> Result<Self> {
        let mut out = Vec::new();
        for item in items {
            let item = item.as_ref();
            let bad = |m: &str| ConfigError::new("--set", format!("`{item}`: {m}"));
            let (key, value) = item.split_once('=').ok_or_else(|| bad("expected section.key=value"))?;
            let path: Vec<String> = key.trim().split('.').map(|s| s.trim().to_string()).collect();
            if path.iter().any(|s| s.is_empty()) {
                return Err(bad("the key has an empty part"));
            }
            if path[0] == EXTENDS {
                return Err(bad("`extends` names a file's base and cannot be set from the command line"));
            }
            let value = parse_value(value.trim())
                .ok_or_else(|| bad("the value is not TOML (quote strings with spaces)"))?;
            out.push((path, value));
        }
        Ok(Overrides(out))
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The overrides whose first key is `section`, with that key removed: how a config that names
    /// another file (`model = "model.toml"`) hands `--set model.width=…` on to it.
    pub fn section(&self, section: &str) -> Overrides {
        Overrides(
            self.0
                .iter()
                .filter(|(k, _)| k.len() > 1 && k[0] == section)
                .map(|(k, v)| (k[1..].to_vec(), v.clone()))
                .collect(),
        )
    }

    /// The overrides whose first key is not one of `sections` (or that set `sections` themselves).
    pub fn without_sections(&self, sections: &[&str]) -> Overrides {
        Overrides(
            self.0
                .iter()
                .filter(|(k, _)| k.len() == 1 || !sections.contains(&k[0].as_str()))
                .cloned()
                .collect(),
        )
    }

    /// Sets every override in `table`, creating tables on the way; setting a key inside a value
    /// that is not a table is an error naming the key.
    pub fn apply(&self, table: &mut Table) -> Result<()> {
        for (path, value) in &self.0 {
            let mut t = &mut *table;
            for (i, part) in path[..path.len() - 1].iter().enumerate() {
                let entry = t.entry(part.clone()).or_insert_with(|| Value::Table(Table::new()));
                t = entry.as_table_mut().ok_or_else(|| {
                    ConfigError::new("--set", format!("`{}` is not a table", path[..=i].join(".")))
                })?;
            }
            t.insert(path[path.len() - 1].clone(), value.clone());
        }
        Ok(())
    }
}

fn parse_value(text: &str) -> Option<Value> {
    let doc = format!("v = {text}");
    match toml::from_str::<Table>(&doc) {
        Ok(mut t) => t.remove("v"),
        Err(_) if !text.is_empty() && text.chars().all(|c| c.is_alphanumeric() || "_-./".contains(c)) => {
            Some(Value::String(text.to_string()))
        }
        Err(_) => None,
    }
}

/// Merges `overlay` into `base`, key by key (see the module doc).
pub fn merge(base: &mut Table, overlay: Table) {
    for (key, value) in overlay {
        match (base.get_mut(&key), value) {
            (Some(Value::Table(b)), Value::Table(o)) => merge(b, o),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

/// Reads `path` with its chain of bases merged in (`extends` removed), and the files read, the
/// overlay first.
pub fn read_layered(path: &Path) -> Result<(Table, Vec<PathBuf>)> {
    resolve(read_table(path)?, path)
}

/// Merges the chain of bases under `table`, the parsed text of `origin`.
fn resolve(mut table: Table, origin: &Path) -> Result<(Table, Vec<PathBuf>)> {
    let mut chain = vec![origin.to_path_buf()];
    let mut layers = Vec::new();
    while let Some(base) = table.remove(EXTENDS) {
        let here = chain.last().expect("the chain starts with the file itself");
        let name = base
            .as_str()
            .ok_or_else(|| ConfigError::new(here, format!("`{EXTENDS}` must be a file name (a string)")))?;
        let base_path = here.parent().unwrap_or(Path::new(".")).join(name);
        if chain.contains(&base_path) || chain.len() > MAX_DEPTH {
            return Err(ConfigError::new(here, format!("`{EXTENDS} = \"{name}\"` makes a cycle of bases")));
        }
        layers.push(table);
        table = read_table(&base_path)?;
        chain.push(base_path);
    }
    for overlay in layers.into_iter().rev() {
        merge(&mut table, overlay);
    }
    Ok((table, chain))
}

fn read_table(path: &Path) -> Result<Table> {
    let text = std::fs::read_to_string(path).map_err(|e| ConfigError::new(path, e.to_string()))?;
    toml::from_str::<Table>(&text).map_err(|e| ConfigError::new(path, e.to_string()))
}

/// Reads a config file with its bases and `overrides` into `T`. Errors name the file (and, for a
/// layered file, the chain of bases) and the problem.
pub fn load<T: DeserializeOwned>(path: &Path, overrides: &Overrides) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| ConfigError::new(path, e.to_string()))?;
    from_text(&text, path, overrides)
}

/// [`load`] of a config whose text is already read (an embedded default, say); `origin` names
/// it in errors and is where a relative `extends` is looked for.
pub fn from_text<T: DeserializeOwned>(text: &str, origin: &Path, overrides: &Overrides) -> Result<T> {
    let table: Table =
        toml::from_str(text).map_err(|e: toml::de::Error| ConfigError::new(origin, e.to_string()))?;
    if !table.contains_key(EXTENDS) && overrides.is_empty() {
        return toml::from_str(text).map_err(|e| ConfigError::new(origin, e.to_string()));
    }
    let (mut table, chain) = resolve(table, origin)?;
    overrides.apply(&mut table)?;
    let names: Vec<String> = chain.iter().map(|p| p.display().to_string()).collect();
    let what = if overrides.is_empty() { String::new() } else { " with --set".to_string() };
    T::deserialize(Value::Table(table))
        .map_err(|e| ConfigError::new(origin, format!("{}{what}: {e}", names.join(" over "))))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Cfg {
        name: String,
        train: Train,
        #[serde(default)]
        list: Vec<u32>,
    }
    #[derive(Debug, Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Train {
        epochs: u32,
        lr: f64,
    }

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn overlay_merges_tables_and_replaces_values() {
        let d = tempfile::tempdir().unwrap();
        write(d.path(), "base.toml", "name = \"base\"\nlist = [1, 2]\n[train]\nepochs = 4\nlr = 0.1\n");
        let o = write(
            d.path(),
            "small.toml",
            "extends = \"base.toml\"\nname = \"small\"\nlist = [3]\n[train]\nepochs = 1\n",
        );
        let c: Cfg = load(&o, &Overrides::default()).unwrap();
        assert_eq!(c, Cfg { name: "small".into(), train: Train { epochs: 1, lr: 0.1 }, list: vec![3] });
    }

    #[test]
    fn chains_and_overrides_apply_last() {
        let d = tempfile::tempdir().unwrap();
        write(d.path(), "a.toml", "name = \"a\"\n[train]\nepochs = 4\nlr = 0.1\n");
        write(d.path(), "b.toml", "extends = \"a.toml\"\n[train]\nlr = 0.2\n");
        let c = write(d.path(), "c.toml", "extends = \"b.toml\"\nname = \"c\"\n");
        let set = Overrides::parse(&["train.epochs=9", "name=cli"]).unwrap();
        let cfg: Cfg = load(&c, &set).unwrap();
        assert_eq!(cfg, Cfg { name: "cli".into(), train: Train { epochs: 9, lr: 0.2 }, list: vec![] });
    }

    #[test]
    fn errors_name_the_file_and_the_problem() {
        let d = tempfile::tempdir().unwrap();
        let a = write(d.path(), "a.toml", "extends = \"b.toml\"\n");
        write(d.path(), "b.toml", "extends = \"a.toml\"\n");
        let e = load::<Cfg>(&a, &Overrides::default()).unwrap_err().to_string();
        assert!(e.contains("cycle"), "{e}");
        let m = write(d.path(), "m.toml", "extends = \"missing.toml\"\n");
        let e = load::<Cfg>(&m, &Overrides::default()).unwrap_err().to_string();
        assert!(e.contains("missing.toml"), "{e}");
        let base = write(d.path(), "ok.toml", "name = \"x\"\n[train]\nepochs = 1\nlr = 0.1\n");
        let e = load::<Cfg>(&base, &Overrides::parse(&["train.epoch=3"]).unwrap()).unwrap_err().to_string();
        assert!(e.contains("ok.toml") && e.contains("epoch"), "{e}");
        assert!(Overrides::parse(&["noequals"]).is_err());
        assert!(Overrides::parse(&["a..b=1"]).is_err());
        assert!(Overrides::parse(&["extends=x.toml"]).is_err());
        let e = load::<Cfg>(&base, &Overrides::parse(&["name.inner=1"]).unwrap()).unwrap_err().to_string();
        assert!(e.contains("`name` is not a table"), "{e}");
    }

    #[test]
    fn values_parse_as_toml_with_bare_words_as_strings() {
        let o =
            Overrides::parse(&["a=8", "b=0.5", "c=true", "d=\"two words\"", "e=rgb", "f=[1, 2]"]).unwrap();
        let mut t = Table::new();
        o.apply(&mut t).unwrap();
        assert_eq!(t["a"], Value::Integer(8));
        assert_eq!(t["b"], Value::Float(0.5));
        assert_eq!(t["c"], Value::Boolean(true));
        assert_eq!(t["d"], Value::String("two words".into()));
        assert_eq!(t["e"], Value::String("rgb".into()));
        assert_eq!(t["f"], Value::Array(vec![Value::Integer(1), Value::Integer(2)]));
        assert!(Overrides::parse(&["a=two words"]).is_err());
        let s = Overrides::parse(&["model.width=4", "epochs=2", "crops.size=64"]).unwrap();
        assert_eq!(s.section("model"), Overrides::parse(&["width=4"]).unwrap());
        assert_eq!(s.without_sections(&["model", "crops"]), Overrides::parse(&["epochs=2"]).unwrap());
    }
}
