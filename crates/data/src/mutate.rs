//! Seeded mutations of a valid input, for the robustness tests of every reader (data files,
//! configs, states, checkpoints): each reader must answer every mutation with `Ok` or an error
//! naming the file, never a panic. Deterministic, so a failing case reproduces from its index.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `cases` mutations of `seed_bytes`, each one of: truncation, a bit flip, a random byte, a
/// deleted span, a duplicated span.
pub fn mutations(seed_bytes: &[u8], cases: usize, seed: u64) -> Vec<Vec<u8>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = seed_bytes.len().max(1);
    (0..cases)
        .map(|_| {
            let mut b = seed_bytes.to_vec();
            for _ in 0..rng.random_range(1..=3) {
                let len = b.len().max(1);
                let at = rng.random_range(0..len);
                let last = b.len().saturating_sub(1);
                match rng.random_range(0..5) {
                    0 => b.truncate(at),
                    1 if !b.is_empty() => b[at.min(last)] ^= 1 << rng.random_range(0..8),
                    2 if !b.is_empty() => b[at.min(last)] = rng.random(),
                    3 => {
                        let end = (at + rng.random_range(1..=8)).min(b.len());
                        b.drain(at.min(end)..end);
                    }
                    _ => {
                        let end = (at + rng.random_range(1..=16)).min(b.len());
                        let span: Vec<u8> = b[at.min(end)..end].to_vec();
                        b.splice(at.min(end)..at.min(end), span);
                    }
                }
            }
            b.truncate(4 * n);
            b
        })
        .collect()
}
