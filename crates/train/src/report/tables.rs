//! `report.md` / `report.csv`: per-material accuracy (%) per method as mean ± std over folds, in the
//! layout of the paper's Table I (one column group per dataset) and Table II (RGB only / Depth only /
//! Late fusion / CA fusion on one dataset), plus overall accuracy and macro F1.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use crate::metrics::{Confusion, MeanStd};

/// The test confusion of one method on one fold of one dataset.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FoldResult {
    pub dataset: String,
    pub method: String,
    pub fold: usize,
    pub confusion: Confusion,
}

#[derive(Debug, Clone, Default, Serialize)]
pub struct Report {
    pub title: String,
    pub results: Vec<FoldResult>,
}

/// One cell: per-fold values of a metric for one (dataset, method).
type Column = (String, String);

impl Report {
    fn columns(&self) -> Vec<Column> {
        let mut cols: Vec<Column> = Vec::new();
        for r in &self.results {
            let c = (r.dataset.clone(), r.method.clone());
            if !cols.contains(&c) {
                cols.push(c);
            }
        }
        cols
    }

    fn classes(&self) -> Vec<String> {
        self.results.first().map(|r| r.confusion.classes.clone()).unwrap_or_default()
    }

    fn folds(&self, col: &Column) -> impl Iterator<Item = &FoldResult> {
        self.results.iter().filter(move |r| r.dataset == col.0 && r.method == col.1)
    }

    /// Per-fold values of `f`, skipping folds where it is undefined.
    fn stat(&self, col: &Column, f: impl Fn(&Confusion) -> Option<f64>) -> Option<MeanStd> {
        let v: Vec<f64> = self.folds(col).filter_map(|r| f(&r.confusion)).collect();
        MeanStd::of(&v)
    }

    /// Rows: (label, per-column statistic in [0, 1]).
    fn rows(&self) -> Vec<(String, Vec<Option<MeanStd>>)> {
        let cols = self.columns();
        let mut rows: Vec<(String, Vec<Option<MeanStd>>)> = self
            .classes()
            .iter()
            .enumerate()
            .map(|(k, name)| {
                (capitalise(name), cols.iter().map(|c| self.stat(c, |m| m.class_accuracy(k))).collect())
            })
            .collect();
        rows.push((
            "Overall accuracy".into(),
            cols.iter().map(|c| self.stat(c, |m| Some(m.accuracy()))).collect(),
        ));
        rows.push(("Macro F1".into(), cols.iter().map(|c| self.stat(c, |m| Some(m.macro_f1()))).collect()));
        rows
    }

    pub fn markdown(&self) -> String {
        let cols = self.columns();
        let mut s = String::new();
        if !self.title.is_empty() {
            let _ = writeln!(s, "## {}\n", self.title);
        }
        let multi = cols.iter().map(|c| &c.0).collect::<std::collections::BTreeSet<_>>().len() > 1;
        let head: Vec<String> =
            cols.iter().map(|(d, m)| if multi { format!("{d}: {m}") } else { m.clone() }).collect();
        let _ = writeln!(s, "| Material | {} |", head.join(" | "));
        let _ = writeln!(s, "|---|{}", "---|".repeat(cols.len()));
        for (label, cells) in self.rows() {
            let txt: Vec<String> = cells.iter().map(|c| c.map_or("N/A".into(), pct)).collect();
            let _ = writeln!(s, "| {label} | {} |", txt.join(" | "));
        }
        let folds: Vec<String> = cols.iter().map(|c| self.folds(c).count().to_string()).collect();
        let _ = writeln!(s, "| Folds | {} |", folds.join(" | "));
        if !multi && let Some((d, _)) = cols.first() {
            let _ =
                writeln!(s, "\nDataset: {d}. Per-material accuracy is recall (%), mean ± std over folds.");
        } else {
            let _ = writeln!(s, "\nPer-material accuracy is recall (%), mean ± std over folds.");
        }
        s
    }

    pub fn csv(&self) -> String {
        let cols = self.columns();
        let mut s = String::from("dataset,method,metric,mean,std,folds\n");
        for (label, cells) in self.rows() {
            for ((d, m), c) in cols.iter().zip(cells) {
                match c {
                    Some(v) => {
                        let _ = writeln!(
                            s,
                            "{d},{m},{},{:.6},{:.6},{}",
                            label.to_lowercase(),
                            v.mean,
                            v.std,
                            v.n
                        );
                    }
                    None => {
                        let _ = writeln!(s, "{d},{m},{},,,0", label.to_lowercase());
                    }
                }
            }
        }
        s
    }
}

fn pct(v: MeanStd) -> String {
    if v.n > 1 {
        format!("{:.2} ± {:.2}", 100.0 * v.mean, 100.0 * v.std)
    } else {
        format!("{:.2}", 100.0 * v.mean)
    }
}

fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    c.next().map(|f| f.to_uppercase().collect::<String>() + c.as_str()).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn conf(right_a: u64, wrong_a: u64) -> Confusion {
        let mut c = Confusion::new(vec!["cardboard".into(), "glass".into()]);
        for _ in 0..right_a {
            c.add(0, 0);
        }
        for _ in 0..wrong_a {
            c.add(0, 1);
        }
        c
    }

    #[test]
    fn table_two_layout_with_mean_std_and_na() {
        let mut r = Report { title: "Table II (synthetic)".into(), results: vec![] };
        for (fold, (a, b)) in [(8, 2), (6, 4)].into_iter().enumerate() {
            r.results.push(FoldResult {
                dataset: "synth".into(),
                method: "CA fusion".into(),
                fold,
                confusion: conf(a, b),
            });
        }
        r.results.push(FoldResult {
            dataset: "synth".into(),
            method: "RGB only".into(),
            fold: 0,
            confusion: conf(5, 5),
        });
        let md = r.markdown();
        assert!(md.contains("| Material | CA fusion | RGB only |"), "{md}");
        // Cardboard recall 0.8 and 0.6 → 70.00 ± 14.14; glass has no samples → N/A.
        assert!(md.contains("| Cardboard | 70.00 ± 14.14 | 50.00 |"), "{md}");
        assert!(md.contains("| Glass | N/A | N/A |"), "{md}");
        assert!(md.contains("| Folds | 2 | 1 |"), "{md}");
        let csv = r.csv();
        assert!(csv.contains("synth,CA fusion,cardboard,0.700000,0.141421,2"), "{csv}");
        assert!(csv.contains("synth,RGB only,glass,,,0"), "{csv}");
    }
}
