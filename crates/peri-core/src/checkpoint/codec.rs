//! The checkpoint's byte codec: little-endian values, each array its length (u64) then its
//! elements, opened by a fixed 8-byte tag.

/// Opens every state block.
const TAG: &[u8; 8] = b"PERISTv3";

/// Appends values to a byte buffer.
#[derive(Debug, Default)]
pub(crate) struct Writer {
    pub bytes: Vec<u8>,
}

impl Writer {
    pub fn new() -> Self {
        let mut w = Self::default();
        w.bytes.extend_from_slice(TAG);
        w
    }

    pub fn u64(&mut self, x: u64) {
        self.bytes.extend_from_slice(&x.to_le_bytes());
    }

    pub fn f64(&mut self, x: f64) {
        self.bytes.extend_from_slice(&x.to_le_bytes());
    }

    pub fn f64s(&mut self, xs: impl ExactSizeIterator<Item = f64>) {
        self.u64(xs.len() as u64);
        for x in xs {
            self.f64(x);
        }
    }

    pub fn f32s(&mut self, xs: &[f32]) {
        self.u64(xs.len() as u64);
        for x in xs {
            self.bytes.extend_from_slice(&x.to_le_bytes());
        }
    }

    pub fn u32s(&mut self, xs: &[u32]) {
        self.u64(xs.len() as u64);
        for x in xs {
            self.bytes.extend_from_slice(&x.to_le_bytes());
        }
    }

    pub fn u16s(&mut self, xs: &[u16]) {
        self.u64(xs.len() as u64);
        for x in xs {
            self.bytes.extend_from_slice(&x.to_le_bytes());
        }
    }

    pub fn u8s(&mut self, xs: &[u8]) {
        self.u64(xs.len() as u64);
        self.bytes.extend_from_slice(xs);
    }
}

/// Reads values back, failing with what was expected where the bytes run out or a
/// length differs.
#[derive(Debug)]
pub(crate) struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

fn short(what: &str) -> String {
    format!("the checkpoint ends early (in {what}): the file is truncated or not a checkpoint")
}

impl<'a> Reader<'a> {
    pub fn new(bytes: &'a [u8]) -> Result<Self, String> {
        if bytes.len() < TAG.len() || &bytes[..TAG.len()] != TAG {
            return Err("not a peri simulation state (its first bytes are wrong)".into());
        }
        Ok(Self {
            bytes,
            at: TAG.len(),
        })
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], String> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        let end = end.ok_or_else(|| short(what))?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }

    pub fn u64(&mut self, what: &str) -> Result<u64, String> {
        let b = self.take(8, what)?;
        Ok(u64::from_le_bytes(b.try_into().expect("8 bytes")))
    }

    pub fn f64(&mut self, what: &str) -> Result<f64, String> {
        Ok(f64::from_bits(self.u64(what)?))
    }

    /// A length, which must be `expect` when given.
    fn len(&mut self, what: &str, expect: Option<usize>) -> Result<usize, String> {
        let n = self.u64(what)? as usize;
        match expect {
            Some(e) if e != n => Err(format!(
                "the checkpoint holds {n} values of {what} where this model has {e}: it was written for another deck or resolution"
            )),
            _ => Ok(n),
        }
    }

    pub fn f64s(&mut self, what: &str, expect: Option<usize>) -> Result<Vec<f64>, String> {
        let n = self.len(what, expect)?;
        let b = self.take(n.checked_mul(8).ok_or_else(|| short(what))?, what)?;
        Ok(b.chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect())
    }

    pub fn f32s(&mut self, what: &str) -> Result<Vec<f32>, String> {
        let n = self.len(what, None)?;
        let b = self.take(n.checked_mul(4).ok_or_else(|| short(what))?, what)?;
        Ok(b.chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
            .collect())
    }

    pub fn u32s(&mut self, what: &str) -> Result<Vec<u32>, String> {
        let n = self.len(what, None)?;
        let b = self.take(n.checked_mul(4).ok_or_else(|| short(what))?, what)?;
        Ok(b.chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().expect("4 bytes")))
            .collect())
    }

    pub fn u16s(&mut self, what: &str, expect: Option<usize>) -> Result<Vec<u16>, String> {
        let n = self.len(what, expect)?;
        let b = self.take(n.checked_mul(2).ok_or_else(|| short(what))?, what)?;
        Ok(b.chunks_exact(2)
            .map(|c| u16::from_le_bytes(c.try_into().expect("2 bytes")))
            .collect())
    }

    pub fn u8s(&mut self, what: &str, expect: Option<usize>) -> Result<Vec<u8>, String> {
        let n = self.len(what, expect)?;
        Ok(self.take(n, what)?.to_vec())
    }

    /// A count of `what`, which must be `have` (the model's own).
    pub fn count(&mut self, what: &str, have: usize) -> Result<(), String> {
        let k = self.u64(what)? as usize;
        if k == have {
            Ok(())
        } else {
            Err(format!(
                "the checkpoint has {k} {what} where this model has {have}: another deck"
            ))
        }
    }

    pub fn finish(&self) -> Result<(), String> {
        if self.at == self.bytes.len() {
            Ok(())
        } else {
            Err("the checkpoint has bytes left over: it was written by another version".into())
        }
    }
}
