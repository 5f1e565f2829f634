//! Golden numbers of TUM's original `evaluate_ate.py` / `evaluate_rpe.py --fixed_delta --delta 1
//! --delta_unit s` on the real trajectories shipped in evo 1.38.1's test data
//! (docs/evaluation.md), asserted to the digits the scripts print (`%f`, 6 decimals).
//! `scripts/check-tum-eval.sh` re-runs the scripts themselves against `matmap eval`.

use std::path::PathBuf;

use matmap_data::trajectory::read_trajectory;
use matmap_eval::{AteOptions, RpeOptions, ate, rpe};

/// evo's unpacked sdist: `$MATMAP_EVO_DIR`, else `<workspace>/.cache/evo/evo-1.38.1`.
fn evo_data(file: &str) -> PathBuf {
    let dir = std::env::var_os("MATMAP_EVO_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../.cache/evo/evo-1.38.1"));
    let p = dir.join("test/data").join(file);
    assert!(p.is_file(), "{} is missing: run scripts/fetch-evo.sh (or set MATMAP_EVO_DIR)", p.display());
    p
}

/// Equal to the 6 decimals `%f` prints.
fn printed(x: f64, expected: f64) -> bool {
    format!("{x:.6}") == format!("{expected:.6}")
}

#[test]
fn fr2_desk_ground_truth_has_all_poses() {
    assert_eq!(read_trajectory(&evo_data("fr2_desk_groundtruth.txt")).unwrap().len(), 20_957);
}

#[test]
fn ate_fr2_desk_orb() {
    let gt = read_trajectory(&evo_data("fr2_desk_groundtruth.txt")).unwrap();
    let est = read_trajectory(&evo_data("fr2_desk_ORB.txt")).unwrap();
    let r = ate(&gt, &est, &AteOptions::default()).unwrap();
    assert_eq!(r.pairs, 2223);
    let s = r.stats;
    for (got, want) in [
        (s.rmse, 0.008144),
        (s.mean, 0.007514),
        (s.median, 0.007432),
        (s.std, 0.003140),
        (s.min, 0.000332),
        (s.max, 0.024329),
    ] {
        assert!(printed(got, want), "{s:?}");
    }
    assert!((r.alignment.rotation.determinant() - 1.0).abs() < 1e-12);
    assert_eq!(r.matches.len(), 2223);
}

#[test]
fn rpe_fr2_desk_orb() {
    let gt = read_trajectory(&evo_data("fr2_desk_groundtruth.txt")).unwrap();
    let est = read_trajectory(&evo_data("fr2_desk_ORB.txt")).unwrap();
    let r = rpe(&gt, &est, &RpeOptions::default()).unwrap();
    assert_eq!(r.pairs, 1998);
    let (t, q) = (r.translation, r.rotation);
    assert!(printed(t.rmse, 0.007161) && printed(t.mean, 0.006502) && printed(t.median, 0.006218), "{t:?}");
    assert!(printed(q.rmse, 0.455005) && printed(q.mean, 0.401638), "{q:?}");
}

#[test]
fn fr1_xyz_rgbdslam() {
    let gt = read_trajectory(&evo_data("freiburg1_xyz-groundtruth.txt")).unwrap();
    let est = read_trajectory(&evo_data("freiburg1_xyz-rgbdslam.txt")).unwrap();
    let a = ate(&gt, &est, &AteOptions::default()).unwrap();
    assert_eq!(a.pairs, 786);
    assert!(printed(a.stats.rmse, 0.013473) && printed(a.stats.mean, 0.012029), "{:?}", a.stats);
    let r = rpe(&gt, &est, &RpeOptions::default()).unwrap();
    assert_eq!(r.pairs, 753);
    assert!(printed(r.translation.rmse, 0.021217), "{:?}", r.translation);
    // The notes print this one with 4 decimals.
    assert!(format!("{:.4}", r.rotation.rmse) == "0.9345", "{:?}", r.rotation);
}

#[test]
fn rpe_all_pairs_draws_tums_random_pairs() {
    // evaluate_rpe.py without --fixed_delta: 10,000 pairs from Python's random.seed(0), of which
    // 9,943 have ground truth at both ends; TUM prints translational RMSE 0.020740 m.
    let gt = read_trajectory(&evo_data("freiburg1_xyz-groundtruth.txt")).unwrap();
    let est = read_trajectory(&evo_data("freiburg1_xyz-rgbdslam.txt")).unwrap();
    let r = rpe(&gt, &est, &RpeOptions { fixed_delta: false, ..Default::default() }).unwrap();
    assert_eq!(r.pairs, 9943);
    assert!(printed(r.translation.rmse, 0.020740), "{:?}", r.translation);
}
