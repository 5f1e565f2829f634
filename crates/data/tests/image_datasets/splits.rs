use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

use matmap_data::sample::{MaterialDataset, MaterialSample, Split};
use matmap_data::splits::{
    carve_validation, grouped_kfold, instance_disjoint_kfold, limit_per_class, material_labels,
    stratified_holdout, stratified_kfold,
};
use matmap_data::taxonomy::Material;

/// A Washington-like dataset: per material, a number of instances with uneven frame counts.
fn dataset(spec: &[(Material, usize)]) -> MaterialDataset {
    let mut ds = MaterialDataset { format: "washington".into(), ..Default::default() };
    for (mi, &(material, instances)) in spec.iter().enumerate() {
        for i in 0..instances {
            let frames = 3 + (i * 7 + mi * 3) % 5;
            for f in 0..frames {
                ds.samples.push(MaterialSample {
                    rgb: PathBuf::from(format!("m{mi}_{i}_{f}.png")),
                    depth: None,
                    mask: None,
                    loc: None,
                    category: format!("cat{mi}"),
                    instance: Some(format!("cat{mi}_{i}")),
                    video: Some(1),
                    frame: Some(f as u32),
                    material,
                });
            }
        }
    }
    ds
}

fn assert_partition(folds: &[Split], n: usize) {
    let mut seen = vec![0usize; n];
    for s in folds {
        let test: BTreeSet<_> = s.test.iter().collect();
        assert!(s.train.iter().all(|i| !test.contains(i)), "{} overlaps", s.name);
        assert_eq!(s.train.len() + s.test.len(), n);
        for &i in &s.test {
            seen[i] += 1;
        }
    }
    assert!(seen.iter().all(|&c| c == 1), "every sample is tested exactly once");
}

#[test]
fn stratified_kfold_balances_each_label_and_is_seeded() {
    let labels: Vec<u8> = (0..103).map(|i| (i % 7 % 3) as u8).collect();
    let folds = stratified_kfold(&labels, 5, 42).unwrap();
    assert_eq!(folds.len(), 5);
    assert_partition(&folds, labels.len());
    for l in 0..3u8 {
        let total = labels.iter().filter(|&&x| x == l).count();
        for s in &folds {
            let n = s.test.iter().filter(|&&i| labels[i] == l).count();
            assert!(n.abs_diff(total / 5) <= 1, "label {l}: {n} of {total} in {}", s.name);
        }
    }
    let sizes: Vec<usize> = folds.iter().map(|s| s.test.len()).collect();
    assert!(sizes.iter().max().unwrap() - sizes.iter().min().unwrap() <= 1, "{sizes:?}");
    assert_eq!(folds, stratified_kfold(&labels, 5, 42).unwrap());
    assert_ne!(folds, stratified_kfold(&labels, 5, 43).unwrap());
    assert!(stratified_kfold(&labels, 1, 0).is_err());
    assert!(stratified_kfold(&labels[..3], 5, 0).is_err());
}

#[test]
fn instance_disjoint_folds_never_share_an_instance_and_stratify() {
    let ds = dataset(&[
        (Material::Ceramic, 10),
        (Material::Metal, 7),
        (Material::Sponge, 5),
        (Material::Rubber, 2),
    ]);
    let folds = instance_disjoint_kfold(&ds, 5, 9).unwrap();
    assert_eq!(folds.len(), 5);
    assert_partition(&folds, ds.samples.len());
    let inst = |i: usize| ds.samples[i].instance.clone().unwrap();
    for s in &folds {
        let train: BTreeSet<_> = s.train.iter().map(|&i| inst(i)).collect();
        let test: BTreeSet<_> = s.test.iter().map(|&i| inst(i)).collect();
        assert!(train.is_disjoint(&test), "{}: instance in train and test", s.name);
        assert!(!s.test.is_empty());
    }
    // Stratified as far as instance counts allow: each fold's test side holds ⌊n/5⌋ or ⌈n/5⌉ of
    // a material's n instances, and its sample share is within one instance's size (≤ 7 frames
    // here) of the others'; rubber (2 instances) is in exactly two folds.
    let labels = material_labels(&ds);
    for (m, n) in [(Material::Ceramic, 10), (Material::Metal, 7), (Material::Sponge, 5)] {
        let total = labels.iter().filter(|&&x| x == m).count();
        let mut counts = Vec::new();
        for s in &folds {
            let insts: BTreeSet<_> = s.test.iter().filter(|&&i| labels[i] == m).map(|&i| inst(i)).collect();
            assert!(
                insts.len() == n / 5 || insts.len() == n.div_ceil(5),
                "{m}: {} in {}",
                insts.len(),
                s.name
            );
            counts.push(s.test.iter().filter(|&&i| labels[i] == m).count());
        }
        let spread = counts.iter().max().unwrap() - counts.iter().min().unwrap();
        assert!(spread <= 7, "{m}: {counts:?} of {total}");
    }
    let rubber_folds = folds.iter().filter(|s| s.test.iter().any(|&i| labels[i] == Material::Rubber)).count();
    assert_eq!(rubber_folds, 2);
    assert_eq!(folds, instance_disjoint_kfold(&ds, 5, 9).unwrap());
    assert_ne!(folds, instance_disjoint_kfold(&ds, 5, 10).unwrap());
}

#[test]
fn instance_folds_need_instances_and_enough_of_them() {
    let mut ds = dataset(&[(Material::Metal, 3)]);
    let e = instance_disjoint_kfold(&ds, 5, 0).unwrap_err().to_string();
    assert!(e.contains("5 folds") && e.contains("3"), "{e}");
    ds.samples[2].instance = None;
    let e = instance_disjoint_kfold(&ds, 2, 0).unwrap_err().to_string();
    assert!(e.contains("m0_0_2.png") && e.contains("instance"), "{e}");
    let e = grouped_kfold(&["a", "a", "b"], &[1, 2, 1], 2, 0).unwrap_err().to_string();
    assert!(e.contains("one label"), "{e}");
}

#[test]
fn holdout_and_validation_carve_out() {
    let labels: Vec<u8> = (0..60).map(|i| (i % 3) as u8).collect();
    let h = stratified_holdout(&labels, 0.5, 1).unwrap();
    for l in 0..3 {
        assert_eq!(h.test.iter().filter(|&&i| labels[i] == l).count(), 10);
    }
    assert_eq!(h, stratified_holdout(&labels, 0.5, 1).unwrap());
    assert_ne!(h.test, stratified_holdout(&labels, 0.5, 2).unwrap().test);
    assert!(stratified_holdout(&labels, 1.0, 1).is_err());

    // Per-sample carve-out: 20 % of each label's training samples.
    let own: Vec<usize> = (0..labels.len()).collect();
    let v = carve_validation(&h, &own, &labels, 0.2, 5).unwrap();
    assert_eq!(v.test, h.test);
    assert_eq!(v.train.len() + v.validate.len(), h.train.len());
    for l in 0..3 {
        assert_eq!(v.validate.iter().filter(|&&i| labels[i] == l).count(), 2);
    }
    assert_eq!(v, carve_validation(&h, &own, &labels, 0.2, 5).unwrap());

    // Grouped carve-out on an instance fold: validation instances leave train whole.
    let ds = dataset(&[(Material::Ceramic, 10), (Material::Metal, 8)]);
    let fold = &instance_disjoint_kfold(&ds, 5, 3).unwrap()[0];
    let groups: Vec<String> = ds.samples.iter().map(|s| s.instance.clone().unwrap()).collect();
    let v = carve_validation(fold, &groups, &material_labels(&ds), 0.25, 4).unwrap();
    let set = |idx: &[usize]| idx.iter().map(|&i| groups[i].clone()).collect::<BTreeSet<_>>();
    assert!(set(&v.train).is_disjoint(&set(&v.validate)));
    assert!(set(&v.validate).is_disjoint(&set(&v.test)));
    let per_material: BTreeMap<Material, usize> = v.validate.iter().fold(BTreeMap::new(), |mut m, &i| {
        *m.entry(ds.samples[i].material).or_insert(0) += 1;
        m
    });
    assert_eq!(per_material.len(), 2, "both materials in validation");
    assert_ne!(
        v.validate,
        carve_validation(fold, &groups, &material_labels(&ds), 0.25, 99).unwrap().validate
    );
}

#[test]
fn limit_per_class_keeps_n_per_material_spread_over_instances() {
    let ds = dataset(&[(Material::Glass, 4), (Material::Wood, 1), (Material::Metal, 3)]);
    let all: Vec<usize> = (0..ds.samples.len()).collect();
    let kept = limit_per_class(&ds, &all, 3);
    assert!(kept.windows(2).all(|w| w[0] < w[1]), "ascending");
    let mut per: BTreeMap<Material, Vec<&str>> = BTreeMap::new();
    for &i in &kept {
        per.entry(ds.samples[i].material).or_default().push(ds.samples[i].instance.as_deref().unwrap());
    }
    // Glass and metal: three samples from three different instances; wood has one instance, so
    // its three samples are that instance's first three frames.
    for m in [Material::Glass, Material::Metal] {
        let inst: BTreeSet<_> = per[&m].iter().collect();
        assert_eq!((per[&m].len(), inst.len()), (3, 3), "{m:?}");
    }
    assert_eq!(per[&Material::Wood].len(), 3);
    let wood: Vec<u32> = kept
        .iter()
        .filter(|&&i| ds.samples[i].material == Material::Wood)
        .map(|&i| ds.samples[i].frame.unwrap())
        .collect();
    assert_eq!(wood, vec![0, 1, 2]);
    // A subset of a subset; and n larger than what there is keeps everything.
    let half: Vec<usize> = all.iter().copied().filter(|i| i % 2 == 0).collect();
    assert!(limit_per_class(&ds, &half, 2).iter().all(|i| i % 2 == 0));
    assert_eq!(limit_per_class(&ds, &all, 1000), all);
    assert!(limit_per_class(&ds, &all, 0).is_empty());
}
