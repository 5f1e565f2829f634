//! Python's `random` module, as far as TUM's `evaluate_rpe.py` uses it (`random.seed(0)`,
//! `random.sample`, `random.randint`), so that matmap draws the same random pose pairs as the
//! benchmark script when there are more than `max_pairs`.
//!
//! The generator is the Mersenne Twister MT19937 (Matsumoto & Nishimura, ACM TOMACS 1998) with
//! its reference `init_by_array` seeding, fed the seed's 32-bit words as CPython does; integers
//! below `n` are drawn by rejection from `bit_length(n)` random bits (CPython's `_randbelow`).

const N: usize = 624;
const M: usize = 397;

pub(crate) struct PyRandom {
    mt: [u32; N],
    index: usize,
}

impl PyRandom {
    /// `random.seed(seed)` for a non-negative integer seed.
    pub(crate) fn new(seed: u64) -> PyRandom {
        let key: Vec<u32> =
            if seed >> 32 == 0 { vec![seed as u32] } else { vec![seed as u32, (seed >> 32) as u32] };
        let mut r = PyRandom { mt: [0; N], index: N };
        r.init_genrand(19_650_218);
        let (mut i, mut j) = (1usize, 0usize);
        for _ in 0..N.max(key.len()) {
            let prev = r.mt[i - 1] ^ (r.mt[i - 1] >> 30);
            r.mt[i] = (r.mt[i] ^ prev.wrapping_mul(1_664_525)).wrapping_add(key[j]).wrapping_add(j as u32);
            i += 1;
            j += 1;
            if i >= N {
                r.mt[0] = r.mt[N - 1];
                i = 1;
            }
            if j >= key.len() {
                j = 0;
            }
        }
        for _ in 0..N - 1 {
            let prev = r.mt[i - 1] ^ (r.mt[i - 1] >> 30);
            r.mt[i] = (r.mt[i] ^ prev.wrapping_mul(1_566_083_941)).wrapping_sub(i as u32);
            i += 1;
            if i >= N {
                r.mt[0] = r.mt[N - 1];
                i = 1;
            }
        }
        r.mt[0] = 0x8000_0000;
        r
    }

    fn init_genrand(&mut self, s: u32) {
        self.mt[0] = s;
        for i in 1..N {
            let prev = self.mt[i - 1] ^ (self.mt[i - 1] >> 30);
            self.mt[i] = 1_812_433_253u32.wrapping_mul(prev).wrapping_add(i as u32);
        }
        self.index = N;
    }

    fn twist(&mut self) {
        for i in 0..N {
            let y = (self.mt[i] & 0x8000_0000) | (self.mt[(i + 1) % N] & 0x7fff_ffff);
            let mag = if y & 1 == 1 { 0x9908_b0df } else { 0 };
            self.mt[i] = self.mt[(i + M) % N] ^ (y >> 1) ^ mag;
        }
        self.index = 0;
    }

    /// One tempered 32-bit output.
    pub(crate) fn next_u32(&mut self) -> u32 {
        if self.index >= N {
            self.twist();
        }
        let mut y = self.mt[self.index];
        self.index += 1;
        y ^= y >> 11;
        y ^= (y << 7) & 0x9d2c_5680;
        y ^= (y << 15) & 0xefc6_0000;
        y ^ (y >> 18)
    }

    /// `random.getrandbits(k)` for `1 ≤ k ≤ 64` (32-bit words, least significant first).
    pub(crate) fn getrandbits(&mut self, k: u32) -> u64 {
        if k <= 32 {
            u64::from(self.next_u32() >> (32 - k))
        } else {
            let lo = u64::from(self.next_u32());
            let hi = u64::from(self.next_u32() >> (64 - k));
            lo | (hi << 32)
        }
    }

    /// `random._randbelow(n)`: uniform in `0..n`, `n ≥ 1`.
    pub(crate) fn randbelow(&mut self, n: usize) -> usize {
        let k = usize::BITS - n.leading_zeros();
        loop {
            let r = self.getrandbits(k) as usize;
            if r < n {
                return r;
            }
        }
    }

    /// `random.sample(population, k)` for a population `0..n`, `k ≤ n`: the chosen indices in
    /// the order Python returns them.
    pub(crate) fn sample(&mut self, n: usize, k: usize) -> Vec<usize> {
        // CPython picks from a shrinking pool for small populations, else by rejection of
        // repeats from a set; the two draw different numbers, so both are reproduced.
        let mut setsize = 21usize;
        if k > 5 {
            // 4 ** ceil(log(3k, 4))
            let target = (k * 3) as f64;
            setsize += 4usize.pow(target.log(4.0).ceil() as u32);
        }
        let mut out = Vec::with_capacity(k);
        if n <= setsize {
            let mut pool: Vec<usize> = (0..n).collect();
            for i in 0..k {
                let j = self.randbelow(n - i);
                out.push(pool[j]);
                pool[j] = pool[n - i - 1];
            }
        } else {
            let mut selected = std::collections::HashSet::with_capacity(k);
            for _ in 0..k {
                let mut j = self.randbelow(n);
                while !selected.insert(j) {
                    j = self.randbelow(n);
                }
                out.push(j);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference values printed by CPython 3.11's `random` with the same calls.
    #[test]
    fn reproduces_cpython() {
        let mut r = PyRandom::new(0);
        assert_eq!([r.next_u32(), r.next_u32(), r.next_u32()], [3626764237, 1654615998, 3255389356]);
        assert_eq!(PyRandom::new(0).sample(100_000, 5), vec![50494, 99346, 55125, 5306, 33936]);
        assert_eq!(PyRandom::new(0).sample(20_000, 5), vec![12623, 13781, 1326, 8484, 16753]);
        let mut r = PyRandom::new(0);
        let ints: Vec<usize> = (0..5).map(|_| r.randbelow(1000)).collect();
        assert_eq!(ints, vec![864, 394, 776, 911, 430]);
        let mut r = PyRandom::new(12345);
        assert_eq!((r.getrandbits(7), r.getrandbits(40)), (53, 11736793914));
    }
}
