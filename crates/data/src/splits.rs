//! Seeded, reproducible splits and folds over a [`MaterialDataset`] (paper §IV-A: five-fold
//! cross-validation of the material classifier).
//!
//! Every function returns [`Split`]s, i.e. index lists into `samples`, sorted ascending, and is a
//! pure function of its inputs and `seed` (ChaCha8): the same seed gives the same folds on every
//! machine. Labels and groups are generic so the same code stratifies by material, by a dataset's
//! own category, or groups by Washington instance.

use std::collections::BTreeMap;

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use crate::error::{DataError, Result};
use crate::sample::{MaterialDataset, Split};
use crate::taxonomy::Material;

fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

fn check_k(k: usize, available: usize, what: &str) -> Result<()> {
    if k < 2 {
        return Err(DataError::Split(format!("k-fold needs k >= 2, got {k}")));
    }
    if available < k {
        return Err(DataError::Split(format!("{k} folds need at least {k} {what}, found {available}")));
    }
    Ok(())
}

/// Indices grouped by label, in label order; each list ascending.
fn by_label<L: Ord>(labels: &[L]) -> BTreeMap<&L, Vec<usize>> {
    let mut m: BTreeMap<&L, Vec<usize>> = BTreeMap::new();
    for (i, l) in labels.iter().enumerate() {
        m.entry(l).or_default().push(i);
    }
    m
}

/// Builds fold splits from a fold id per sample: fold f tests its own samples, trains on the rest.
fn folds_from_assignment(assign: &[usize], k: usize, prefix: &str) -> Vec<Split> {
    (0..k)
        .map(|f| {
            let (test, train): (Vec<usize>, Vec<usize>) = (0..assign.len()).partition(|&i| assign[i] == f);
            Split { name: format!("{prefix}{}", f + 1), train, validate: Vec::new(), test }
        })
        .collect()
}

/// Stratified k-fold: each label's samples are shuffled and dealt round-robin over the folds, the
/// dealing position carrying on from one label to the next, so every fold holds within one sample
/// of `1/k` of each label and the fold sizes differ by at most one.
pub fn stratified_kfold<L: Ord>(labels: &[L], k: usize, seed: u64) -> Result<Vec<Split>> {
    check_k(k, labels.len(), "samples")?;
    let mut rng = rng(seed);
    let mut assign = vec![0usize; labels.len()];
    let mut pos = 0usize;
    for (_, mut idx) in by_label(labels) {
        idx.shuffle(&mut rng);
        for i in idx {
            assign[i] = pos % k;
            pos += 1;
        }
    }
    Ok(folds_from_assignment(&assign, k, "fold"))
}

/// A stratified hold-out: per label, `test_fraction` of the samples (rounded) go to test, the rest
/// to train; a label with two or more samples keeps at least one on each side. FMD's protocol
/// (Liu et al. 2010: 50 train / 50 test per class) is `test_fraction = 0.5`.
pub fn stratified_holdout<L: Ord>(labels: &[L], test_fraction: f64, seed: u64) -> Result<Split> {
    if !(test_fraction > 0.0 && test_fraction < 1.0) {
        return Err(DataError::Split(format!("test fraction must be in (0, 1), got {test_fraction}")));
    }
    if labels.len() < 2 {
        return Err(DataError::Split(format!("a hold-out needs at least 2 samples, found {}", labels.len())));
    }
    let mut rng = rng(seed);
    let mut split = Split { name: "holdout".into(), ..Default::default() };
    for (_, mut idx) in by_label(labels) {
        idx.shuffle(&mut rng);
        let n = idx.len();
        let mut n_test = (n as f64 * test_fraction).round() as usize;
        if n >= 2 {
            n_test = n_test.clamp(1, n - 1);
        }
        split.test.extend_from_slice(&idx[..n_test]);
        split.train.extend_from_slice(&idx[n_test..]);
    }
    split.train.sort_unstable();
    split.test.sort_unstable();
    Ok(split)
}

/// One group (e.g. an object instance) with its label and samples.
struct Group<'a, L> {
    label: &'a L,
    members: Vec<usize>,
}

fn collect_groups<'a, G: Ord, L: Ord>(
    groups: &'a [G],
    labels: &'a [L],
) -> Result<BTreeMap<&'a G, Group<'a, L>>> {
    if groups.len() != labels.len() {
        return Err(DataError::Split(format!("{} groups for {} labels", groups.len(), labels.len())));
    }
    let mut m: BTreeMap<&G, Group<L>> = BTreeMap::new();
    for (i, (g, l)) in groups.iter().zip(labels).enumerate() {
        let e = m.entry(g).or_insert(Group { label: l, members: Vec::new() });
        if e.label != l {
            return Err(DataError::Split(format!(
                "sample {i} has another label than the rest of its group; a group must have one label"
            )));
        }
        e.members.push(i);
    }
    Ok(m)
}

/// Group k-fold: whole groups go to one fold, so no group is in both train and test of a fold.
///
/// Stratified as far as group counts allow: per label (in label order) the groups are shuffled and
/// each goes to the fold that so far holds the fewest groups of that label, then the fewest samples
/// of that label, then the fewest samples overall, then the lowest fold number. So each fold gets
/// ⌊n/k⌋ or ⌈n/k⌉ of a label's n groups, and its sample share as even as the group sizes allow. A
/// label with fewer groups than folds is absent from the test side of some folds. With at least `k`
/// groups every fold's test side is non-empty.
pub fn grouped_kfold<G: Ord, L: Ord>(groups: &[G], labels: &[L], k: usize, seed: u64) -> Result<Vec<Split>> {
    let grouped = collect_groups(groups, labels)?;
    check_k(k, grouped.len(), "groups")?;
    let mut per_label: BTreeMap<&L, Vec<&Group<L>>> = BTreeMap::new();
    for g in grouped.values() {
        per_label.entry(g.label).or_default().push(g);
    }
    let mut rng = rng(seed);
    let mut assign = vec![0usize; labels.len()];
    let mut total = vec![0usize; k];
    for (_, mut gs) in per_label {
        gs.shuffle(&mut rng);
        let mut groups_of_label = vec![0usize; k];
        let mut of_label = vec![0usize; k];
        for g in gs {
            let f = (0..k).min_by_key(|&f| (groups_of_label[f], of_label[f], total[f], f)).unwrap_or(0);
            groups_of_label[f] += 1;
            of_label[f] += g.members.len();
            total[f] += g.members.len();
            for &i in &g.members {
                assign[i] = f;
            }
        }
    }
    Ok(folds_from_assignment(&assign, k, "fold"))
}

/// The 5-fold (or k-fold) instance-disjoint split of Washington-layout data, stratified by
/// material: every sample must carry its `instance`.
pub fn instance_disjoint_kfold(ds: &MaterialDataset, k: usize, seed: u64) -> Result<Vec<Split>> {
    let instances = instance_ids(ds)?;
    grouped_kfold(&instances, &material_labels(ds), k, seed)
}

/// Moves a stratified `fraction` of `split.train` into `split.validate`, whole groups at a time
/// (pass each sample's own index as its group for a per-sample carve-out). Per label, shuffled
/// groups move until the moved samples reach `fraction` of that label's training samples; a
/// label's last training group always stays in train.
pub fn carve_validation<G: Ord, L: Ord>(
    split: &Split,
    groups: &[G],
    labels: &[L],
    fraction: f64,
    seed: u64,
) -> Result<Split> {
    if !(fraction > 0.0 && fraction < 1.0) {
        return Err(DataError::Split(format!("validation fraction must be in (0, 1), got {fraction}")));
    }
    if groups.len() != labels.len() {
        return Err(DataError::Split(format!("{} groups for {} labels", groups.len(), labels.len())));
    }
    if let Some(&bad) = split.train.iter().find(|&&i| i >= labels.len()) {
        return Err(DataError::Split(format!(
            "train index {bad} is out of range ({} samples)",
            labels.len()
        )));
    }
    // label -> group -> training members; a group with two labels could end up on both sides.
    let mut label_of: BTreeMap<&G, &L> = BTreeMap::new();
    let mut per_label: BTreeMap<&L, BTreeMap<&G, Vec<usize>>> = BTreeMap::new();
    for &i in &split.train {
        if *label_of.entry(&groups[i]).or_insert(&labels[i]) != &labels[i] {
            return Err(DataError::Split(format!(
                "sample {i} has another label than the rest of its group; a group must have one label"
            )));
        }
        per_label.entry(&labels[i]).or_default().entry(&groups[i]).or_default().push(i);
    }
    let mut rng = rng(seed);
    let mut moved = Vec::new();
    for (_, gs) in per_label {
        let n: usize = gs.values().map(Vec::len).sum();
        let target = (n as f64 * fraction).round() as usize;
        let mut gs: Vec<Vec<usize>> = gs.into_values().collect();
        gs.shuffle(&mut rng);
        let mut taken = 0;
        let mut remaining = gs.len();
        for g in gs {
            if taken >= target || remaining <= 1 {
                break;
            }
            taken += g.len();
            remaining -= 1;
            moved.extend(g);
        }
    }
    moved.sort_unstable();
    let train = split.train.iter().copied().filter(|i| moved.binary_search(i).is_err()).collect();
    let mut validate = split.validate.clone();
    validate.extend(moved);
    validate.sort_unstable();
    Ok(Split { name: split.name.clone(), train, validate, test: split.test.clone() })
}

/// At most `n` of `indices` per material, for a dry run of a protocol on a few samples: per
/// material the samples are dealt round-robin over their groups (Washington instances, else each
/// sample its own group), in index order within a group and group order by first index, and the
/// first `n` dealt are kept. A subset of a fold's part therefore spans as many objects as it can.
/// The kept indices are ascending.
pub fn limit_per_class(ds: &MaterialDataset, indices: &[usize], n: usize) -> Vec<usize> {
    let mut per_label: BTreeMap<Material, Vec<Vec<usize>>> = BTreeMap::new();
    let mut group_of: BTreeMap<(Material, &str), usize> = BTreeMap::new();
    for &i in indices {
        let s = &ds.samples[i];
        let groups = per_label.entry(s.material).or_default();
        match s.instance.as_deref() {
            Some(inst) => {
                let g = *group_of.entry((s.material, inst)).or_insert_with(|| {
                    groups.push(Vec::new());
                    groups.len() - 1
                });
                groups[g].push(i);
            }
            None => groups.push(vec![i]),
        }
    }
    let mut kept = Vec::new();
    for groups in per_label.values() {
        let mut taken = 0;
        let mut round = 0;
        while taken < n && groups.iter().any(|g| g.len() > round) {
            for g in groups {
                if taken < n
                    && let Some(&i) = g.get(round)
                {
                    kept.push(i);
                    taken += 1;
                }
            }
            round += 1;
        }
    }
    kept.sort_unstable();
    kept
}

/// Each sample's taxonomy material, the usual stratification label.
pub fn material_labels(ds: &MaterialDataset) -> Vec<Material> {
    ds.samples.iter().map(|s| s.material).collect()
}

/// Each sample's dataset category (FMD's "per class" protocols stratify by it).
pub fn category_labels(ds: &MaterialDataset) -> Vec<&str> {
    ds.samples.iter().map(|s| s.category.as_str()).collect()
}

/// Each sample's instance id; an error if any sample has none (only Washington-layout data has).
pub fn instance_ids(ds: &MaterialDataset) -> Result<Vec<&str>> {
    ds.samples
        .iter()
        .map(|s| {
            s.instance.as_deref().ok_or_else(|| {
                DataError::format(
                    &s.rgb,
                    "sample has no instance id: instance-disjoint folds need Washington-layout data",
                )
            })
        })
        .collect()
}
