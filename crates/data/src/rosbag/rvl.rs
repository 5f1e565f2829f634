//! RVL, the lossless depth codec of Wilson, "Fast Lossless Depth Image Compression" (ISS
//! 2017), as compressed_depth_image_transport's `compressedDepth rvl` uses it.
//!
//! The stream is a run of 32-bit little-endian words, each holding eight 4-bit nibbles from
//! the most significant one down. A value is written in variable-length nibbles, low 3 bits
//! first, the nibble's high bit saying "more follows". Pixels are coded as alternating runs:
//! a count of zeros, a count of non-zeros, then each non-zero as the zigzag-coded
//! (`(d << 1) ^ (d >> 31)`) difference to the previous non-zero value. In a compressedDepth
//! message the RVL stream is preceded by u32 width and u32 height.

/// Reads nibbles from the word stream; `None` past its end.
struct Nibbles<'a> {
    words: std::slice::ChunksExact<'a, u8>,
    word: u32,
    left: u32,
}

impl Nibbles<'_> {
    fn next(&mut self) -> Option<u32> {
        if self.left == 0 {
            let w = self.words.next()?;
            self.word = u32::from_le_bytes([w[0], w[1], w[2], w[3]]);
            self.left = 8;
        }
        let n = self.word >> 28;
        self.word <<= 4;
        self.left -= 1;
        Some(n)
    }

    /// One variable-length value (at most 11 nibbles fit a u32; more is corruption).
    fn value(&mut self) -> Result<u32, String> {
        let mut v: u64 = 0;
        for shift in (0..33).step_by(3) {
            let n = self.next().ok_or("RVL stream ends inside a value")?;
            v |= ((n & 7) as u64) << shift;
            if n & 8 == 0 {
                return u32::try_from(v).map_err(|_| "RVL value overflows 32 bits".to_string());
            }
        }
        Err("RVL value longer than 32 bits".into())
    }
}

/// Decodes `count` 16-bit pixels from an RVL stream; every run length is checked against the
/// pixels still expected, so corrupt input is an error, never an overrun.
pub fn decode(stream: &[u8], count: usize) -> Result<Vec<u16>, String> {
    let mut nib = Nibbles { words: stream.chunks_exact(4), word: 0, left: 0 };
    let mut out = Vec::with_capacity(count.min(stream.len().saturating_mul(8)));
    let mut previous: u16 = 0;
    while out.len() < count {
        let left = count - out.len();
        let zeros = nib.value()? as usize;
        if zeros > left {
            return Err(format!("RVL run of {zeros} zeros overruns the {left} pixels left"));
        }
        out.resize(out.len() + zeros, 0);
        let nonzeros = nib.value()? as usize;
        if nonzeros > count - out.len() {
            return Err(format!(
                "RVL run of {nonzeros} values overruns the {} pixels left",
                count - out.len()
            ));
        }
        for _ in 0..nonzeros {
            let z = nib.value()?;
            let delta = ((z >> 1) as i32) ^ -((z & 1) as i32);
            previous = (previous as i32).wrapping_add(delta) as u16;
            out.push(previous);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The encoder, written from the paper's description, to round-trip the decoder.
    fn encode(px: &[u16]) -> Vec<u8> {
        let (mut words, mut word, mut n) = (Vec::<u32>::new(), 0u32, 0);
        let mut put = |mut v: u32| loop {
            let mut nibble = v & 7;
            v >>= 3;
            if v != 0 {
                nibble |= 8;
            }
            word = (word << 4) | nibble;
            n += 1;
            if n == 8 {
                words.push(word);
                (word, n) = (0, 0);
            }
            if v == 0 {
                break;
            }
        };
        let mut i = 0;
        let mut prev = 0i32;
        while i < px.len() {
            let z = px[i..].iter().take_while(|&&v| v == 0).count();
            put(z as u32);
            i += z;
            let nz = px[i..].iter().take_while(|&&v| v != 0).count();
            put(nz as u32);
            for &v in &px[i..i + nz] {
                let d = v as i32 - prev;
                put(((d << 1) ^ (d >> 31)) as u32);
                prev = v as i32;
            }
            i += nz;
        }
        if n > 0 {
            words.push(word << (4 * (8 - n)));
        }
        words.iter().flat_map(|w| w.to_le_bytes()).collect()
    }

    #[test]
    fn round_trips_runs_and_large_deltas() {
        let px: Vec<u16> = (0..1000u32)
            .map(|i| if i % 7 < 2 { 0 } else { (i.wrapping_mul(2654435761u32) >> 16) as u16 | 1 })
            .collect();
        let s = encode(&px);
        assert_eq!(decode(&s, px.len()).unwrap(), px);
        assert_eq!(decode(&encode(&[0; 9]), 9).unwrap(), vec![0; 9]);
        assert_eq!(decode(&encode(&[65535, 1, 65535]), 3).unwrap(), vec![65535, 1, 65535]);
    }

    #[test]
    fn corrupt_streams_are_errors() {
        let s = encode(&[5, 6, 7, 0, 0, 9]);
        assert!(decode(&s[..2], 6).unwrap_err().contains("ends inside"));
        assert!(decode(&s, 4).unwrap_err().contains("overruns"));
        assert!(decode(&[0xff; 8], 1).unwrap_err().contains("32 bits"));
    }
}
