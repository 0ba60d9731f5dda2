//! The checkpoint's byte codec: little-endian values, each array its length (u64) then its
//! elements, opened by a fixed 8-byte tag and grouped in named sections.
//!
//! A section is its name (length, then UTF-8), its payload's length (u64), the payload,
//! and the CRC-32 of all of those. [`Reader::new`] walks and checks every section before a
//! value is read, so a damaged block is refused with the section named before anything
//! is restored.

/// Opens every state block.
const TAG: &[u8; 8] = b"PERISTv6";

/// The longest section name a reader accepts (a damaged length is not read as a name).
const LONGEST_NAME: usize = 64;

/// One section as [`Reader::new`] found it: its name and payload size [bytes].
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    /// What it holds ("nodes", "contact lists").
    pub name: String,
    /// Payload size [bytes].
    pub bytes: usize,
}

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

    /// Writes what `f` writes as the section `name`, with its length and checksum.
    pub fn section(&mut self, name: &str, f: impl FnOnce(&mut Self)) {
        debug_assert!(name.len() <= LONGEST_NAME);
        let start = self.bytes.len();
        self.u64(name.len() as u64);
        self.bytes.extend_from_slice(name.as_bytes());
        let at = self.bytes.len();
        self.u64(0);
        f(self);
        let len = (self.bytes.len() - at - 8) as u64;
        self.bytes[at..at + 8].copy_from_slice(&len.to_le_bytes());
        let crc = crc32fast::hash(&self.bytes[start..]);
        self.bytes.extend_from_slice(&crc.to_le_bytes());
    }
}

/// Reads values back, failing with what was expected where the bytes run out or a
/// length differs.
#[derive(Debug)]
pub(crate) struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
    /// Where the section being read ends: no value is read past it.
    limit: usize,
    /// The sections, as checked.
    pub sections: Vec<Section>,
}

fn short(what: &str) -> String {
    format!(
        "the checkpoint ends early (in {what}): the file is truncated or it was written for another deck"
    )
}

impl<'a> Reader<'a> {
    /// Checks the tag and every section's checksum, naming the first that fails.
    pub fn new(bytes: &'a [u8]) -> Result<Self, String> {
        if bytes.len() < TAG.len() || bytes[..4] != TAG[..4] {
            return Err("not a peri simulation state (its first bytes are wrong)".into());
        }
        if bytes[..TAG.len()] != TAG[..] {
            return Err(format!(
                "a peri simulation state of another format ({}, this peri reads {}): resume it with the peri that wrote it",
                String::from_utf8_lossy(&bytes[..TAG.len()]),
                String::from_utf8_lossy(TAG)
            ));
        }
        let mut sections = Vec::new();
        let mut at = TAG.len();
        while at < bytes.len() {
            let after = sections
                .last()
                .map_or("the tag".to_string(), |s: &Section| {
                    format!("section `{}`", s.name)
                });
            let damaged = || {
                format!("the checkpoint is damaged after {after} (a section's frame is unreadable)")
            };
            let word = |from: usize| -> Option<u64> {
                Some(u64::from_le_bytes(
                    bytes.get(from..from + 8)?.try_into().ok()?,
                ))
            };
            let n = word(at).ok_or_else(damaged)? as usize;
            if n > LONGEST_NAME {
                return Err(damaged());
            }
            let name = bytes
                .get(at + 8..at + 8 + n)
                .and_then(|b| std::str::from_utf8(b).ok())
                .ok_or_else(damaged)?
                .to_string();
            let len = word(at + 8 + n).ok_or_else(|| short(&name))? as usize;
            let end = (at + 16 + n)
                .checked_add(len)
                .filter(|&e| e + 4 <= bytes.len())
                .ok_or_else(|| short(&name))?;
            let stored = u32::from_le_bytes(bytes[end..end + 4].try_into().expect("4 bytes"));
            if crc32fast::hash(&bytes[at..end]) != stored {
                return Err(format!(
                    "the checkpoint's section `{name}` is damaged (its CRC-32 does not match): the file was corrupted after it was written"
                ));
            }
            sections.push(Section { name, bytes: len });
            at = end + 4;
        }
        Ok(Self {
            bytes,
            at: TAG.len(),
            limit: TAG.len(),
            sections,
        })
    }

    /// Reads the section `name` (the next one) with `f`, which must read all of it.
    pub fn section<T>(
        &mut self,
        name: &str,
        f: impl FnOnce(&mut Self) -> Result<T, String>,
    ) -> Result<T, String> {
        let k = self.frame_word(name)? as usize;
        let found = self
            .bytes
            .get(self.at..self.at.saturating_add(k))
            .ok_or_else(|| short(name))?;
        if found != name.as_bytes() {
            return Err(format!(
                "the checkpoint has section `{}` where `{name}` belongs: it was written by another version",
                String::from_utf8_lossy(found)
            ));
        }
        self.at += name.len();
        let len = self.frame_word(name)? as usize;
        self.limit = self.at + len;
        let value = f(self)?;
        if self.at != self.limit {
            return Err(format!(
                "the checkpoint's section `{name}` does not fit this model (bytes left over): another deck or version"
            ));
        }
        self.at += 4;
        self.limit = self.at;
        Ok(value)
    }

    /// A word of a section's frame (which [`Reader::new`] has checked) at the cursor.
    fn frame_word(&mut self, name: &str) -> Result<u64, String> {
        let b = self
            .bytes
            .get(self.at..self.at + 8)
            .ok_or_else(|| short(name))?;
        self.at += 8;
        Ok(u64::from_le_bytes(b.try_into().expect("8 bytes")))
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], String> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.limit);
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
