//! A minimal protobuf wire-format cursor, enough to read TensorBoard events and inspect ONNX
//! graphs without a protobuf code generator.

pub(crate) const WIRE_VARINT: u8 = 0;
pub(crate) const WIRE_I64: u8 = 1;
pub(crate) const WIRE_LEN: u8 = 2;
pub(crate) const WIRE_I32: u8 = 5;

/// A minimal protobuf wire-format cursor.
pub(crate) struct Proto<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Proto<'a> {
    pub(crate) fn new(data: &'a [u8]) -> Self {
        Proto { data, pos: 0 }
    }

    /// Bytes read so far: with the position before a key, the span of one whole field.
    pub(crate) fn pos(&self) -> usize {
        self.pos
    }

    pub(crate) fn key(&mut self) -> std::result::Result<Option<(u64, u8)>, String> {
        if self.pos >= self.data.len() {
            return Ok(None);
        }
        let key = self.varint()?;
        Ok(Some((key >> 3, (key & 7) as u8)))
    }

    pub(crate) fn varint(&mut self) -> std::result::Result<u64, String> {
        let mut value = 0u64;
        for shift in (0..64).step_by(7) {
            let byte = *self.data.get(self.pos).ok_or("truncated varint")?;
            self.pos += 1;
            value |= u64::from(byte & 0x7f) << shift;
            if byte & 0x80 == 0 {
                return Ok(value);
            }
        }
        Err("varint longer than 10 bytes".into())
    }

    pub(crate) fn fixed<const N: usize>(&mut self) -> std::result::Result<[u8; N], String> {
        let b = self.data.get(self.pos..self.pos + N).ok_or("truncated fixed-width field")?;
        self.pos += N;
        Ok(b.try_into().expect("N bytes"))
    }

    pub(crate) fn bytes(&mut self) -> std::result::Result<&'a [u8], String> {
        let len = usize::try_from(self.varint()?).map_err(|_| "field length overflows")?;
        let end = self
            .pos
            .checked_add(len)
            .filter(|&e| e <= self.data.len())
            .ok_or("truncated length-delimited field")?;
        let b = &self.data[self.pos..end];
        self.pos = end;
        Ok(b)
    }

    pub(crate) fn skip(&mut self, wire: u8) -> std::result::Result<(), String> {
        match wire {
            WIRE_VARINT => self.varint().map(drop),
            WIRE_I64 => self.fixed::<8>().map(drop),
            WIRE_LEN => self.bytes().map(drop),
            WIRE_I32 => self.fixed::<4>().map(drop),
            other => Err(format!("unsupported protobuf wire type {other}")),
        }
    }
}

/// Appends a varint.
pub(crate) fn put_varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

/// Appends a length-delimited field.
pub(crate) fn put_len(out: &mut Vec<u8>, field: u64, payload: &[u8]) {
    put_varint(out, (field << 3) | WIRE_LEN as u64);
    put_varint(out, payload.len() as u64);
    out.extend_from_slice(payload);
}
