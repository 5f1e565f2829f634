//! Time association of two stamped streams, exactly as TUM's `associate.py`: every pair closer
//! than `max_difference` is a candidate, candidates are accepted greedily by increasing time
//! difference with each stamp used at most once, and the result is sorted by the first stamp.

/// Returns index pairs `(i, j)` into `first` and `second` (both in any order).
pub fn associate(first: &[f64], second: &[f64], offset: f64, max_difference: f64) -> Vec<(usize, usize)> {
    // Sorting `second` lets each `a` look only at its window instead of all pairs; the accepted
    // set is the same as associate.py's all-pairs version because candidates are the same.
    let mut order: Vec<usize> = (0..second.len()).collect();
    order.sort_by(|&x, &y| second[x].total_cmp(&second[y]));
    let sorted: Vec<f64> = order.iter().map(|&j| second[j] + offset).collect();
    let mut candidates: Vec<(f64, usize, usize)> = Vec::new();
    for (i, &a) in first.iter().enumerate() {
        let lo = sorted.partition_point(|&b| b <= a - max_difference);
        for (k, &b) in sorted.iter().enumerate().skip(lo) {
            if b >= a + max_difference {
                break;
            }
            let d = (a - b).abs();
            if d < max_difference {
                candidates.push((d, i, order[k]));
            }
        }
    }
    // Ties broken by index, as Python's stable sort of (diff, a, b) tuples breaks them by stamp.
    candidates.sort_by(|x, y| {
        x.0.total_cmp(&y.0).then(first[x.1].total_cmp(&first[y.1])).then(second[x.2].total_cmp(&second[y.2]))
    });
    let mut used_a = vec![false; first.len()];
    let mut used_b = vec![false; second.len()];
    let mut matches = Vec::new();
    for (_, i, j) in candidates {
        if !used_a[i] && !used_b[j] {
            used_a[i] = true;
            used_b[j] = true;
            matches.push((i, j));
        }
    }
    matches.sort_by(|x, y| first[x.0].total_cmp(&first[y.0]));
    matches
}

/// The index of the item whose stamp is nearest to `t` in `items` sorted by stamp, and the
/// absolute difference; `None` for an empty slice.
pub fn nearest<T>(items: &[T], t: f64, stamp: impl Fn(&T) -> f64) -> Option<(usize, f64)> {
    let i = items.partition_point(|x| stamp(x) < t);
    [i.checked_sub(1), (i < items.len()).then_some(i)]
        .into_iter()
        .flatten()
        .map(|j| (j, (stamp(&items[j]) - t).abs()))
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn greedy_by_difference_each_used_once() {
        let a = [1.000, 1.010, 2.0];
        let b = [1.011, 1.2, 2.019];
        // 1.010↔1.011 (0.001) wins over 1.000↔1.011 (0.011); 1.000 is then unmatched.
        assert_eq!(associate(&a, &b, 0.0, 0.02), vec![(1, 0), (2, 2)]);
        assert_eq!(associate(&a, &b, 0.0, 0.019), vec![(1, 0)]);
        // Offset is added to the second stream.
        assert_eq!(associate(&[5.0], &[4.0], 1.0, 0.02), vec![(0, 0)]);
    }

    #[test]
    fn matches_brute_force_on_random_stamps() {
        let mut s = 12345u64;
        let mut next = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let a: Vec<f64> = (0..300).map(|i| i as f64 * 0.033 + next() * 0.01).collect();
        let b: Vec<f64> = (0..280).map(|i| i as f64 * 0.0345 + next() * 0.02).collect();
        let mut brute: Vec<(f64, usize, usize)> = Vec::new();
        for (i, x) in a.iter().enumerate() {
            for (j, y) in b.iter().enumerate() {
                if (x - y).abs() < 0.02 {
                    brute.push(((x - y).abs(), i, j));
                }
            }
        }
        brute.sort_by(|p, q| p.partial_cmp(q).unwrap());
        let (mut ua, mut ub, mut m) = (vec![false; a.len()], vec![false; b.len()], vec![]);
        for (_, i, j) in brute {
            if !ua[i] && !ub[j] {
                ua[i] = true;
                ub[j] = true;
                m.push((i, j));
            }
        }
        m.sort();
        assert_eq!(associate(&a, &b, 0.0, 0.02), m);
    }
}
