//! Parquet footers every reader prunes with.
//!
//! parquet-rs 60 declares the column order `IEEE_754_TOTAL_ORDER` (added to
//! the format in 2026) for every FLOAT and DOUBLE column, with no writer
//! option to do otherwise. Readers that predate it — pyarrow 26, and Polars
//! and pandas through it — treat an unknown column order as "statistics
//! unusable": `has_min_max = False` on every float column, so a filter on
//! `bump_height_m` or `peak_moment_Nm` reads every row group. DuckDB reads
//! them. We declare `TYPE_DEFINED_ORDER` instead, the order every reader
//! knows and the one the format prescribed before: our float columns hold
//! no NaN (non-finite results are written as nulls), so the two orders
//! agree on every min and max we write.
//!
//! Both orders encode as a union field header of one byte followed by two
//! stop bytes (compact protocol: field 2 → `0x2C`, field 1 → `0x1C`), so
//! the footer is patched in place, length and offsets unchanged.

use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;

/// Compact-protocol type nibbles.
mod ct {
    pub const STOP: u8 = 0;
    pub const TRUE: u8 = 1;
    pub const FALSE: u8 = 2;
    pub const BYTE: u8 = 3;
    pub const I16: u8 = 4;
    pub const I32: u8 = 5;
    pub const I64: u8 = 6;
    pub const DOUBLE: u8 = 7;
    pub const BINARY: u8 = 8;
    pub const LIST: u8 = 9;
    pub const SET: u8 = 10;
    pub const MAP: u8 = 11;
    pub const STRUCT: u8 = 12;
    pub const UUID: u8 = 13;
}

struct Cursor<'a> {
    b: &'a mut [u8],
    pos: usize,
}

type R<T> = std::result::Result<T, String>;

impl Cursor<'_> {
    fn byte(&mut self) -> R<u8> {
        let v = *self.b.get(self.pos).ok_or("footer ends early")?;
        self.pos += 1;
        Ok(v)
    }

    fn varint(&mut self) -> R<u64> {
        let mut v = 0u64;
        for shift in (0..64).step_by(7) {
            let b = self.byte()?;
            v |= u64::from(b & 0x7f) << shift;
            if b & 0x80 == 0 {
                return Ok(v);
            }
        }
        Err("varint too long".into())
    }

    fn advance(&mut self, n: usize) -> R<()> {
        self.pos = self.pos.checked_add(n).filter(|p| *p <= self.b.len()).ok_or("footer ends early")?;
        Ok(())
    }

    /// Reads a field header: (type, id), with `last` the previous field id of the struct.
    fn field(&mut self, last: i16) -> R<(u8, i16)> {
        let h = self.byte()?;
        let ty = h & 0x0f;
        if ty == ct::STOP {
            return Ok((ct::STOP, 0));
        }
        let delta = (h >> 4) as i16;
        let id = if delta != 0 {
            last + delta
        } else {
            let z = self.varint()?;
            ((z >> 1) as i16) ^ -((z & 1) as i16)
        };
        Ok((ty, id))
    }

    /// (element type, count) of a list or set header.
    fn list_header(&mut self) -> R<(u8, usize)> {
        let h = self.byte()?;
        let n = if h >> 4 == 15 { self.varint()? as usize } else { (h >> 4) as usize };
        Ok((h & 0x0f, n))
    }

    fn skip(&mut self, ty: u8) -> R<()> {
        match ty {
            ct::TRUE | ct::FALSE => Ok(()),
            ct::BYTE => self.advance(1),
            ct::I16 | ct::I32 | ct::I64 => self.varint().map(|_| ()),
            ct::DOUBLE => self.advance(8),
            ct::UUID => self.advance(16),
            ct::BINARY => {
                let n = self.varint()? as usize;
                self.advance(n)
            }
            ct::LIST | ct::SET => {
                let (et, n) = self.list_header()?;
                for _ in 0..n {
                    if et == ct::TRUE || et == ct::FALSE {
                        self.advance(1)?;
                    } else {
                        self.skip(et)?;
                    }
                }
                Ok(())
            }
            ct::MAP => {
                let n = self.varint()? as usize;
                if n > 0 {
                    let kv = self.byte()?;
                    for _ in 0..n {
                        self.skip(kv >> 4)?;
                        self.skip(kv & 0x0f)?;
                    }
                }
                Ok(())
            }
            ct::STRUCT => {
                let mut last = 0;
                loop {
                    let (t, id) = self.field(last)?;
                    if t == ct::STOP {
                        return Ok(());
                    }
                    self.skip(t)?;
                    last = id;
                }
            }
            other => Err(format!("unknown compact type {other}")),
        }
    }
}

/// Rewrites the column orders of a FileMetaData footer in `b`: every
/// `IEEE_754_TOTAL_ORDER` becomes `TYPE_DEFINED_ORDER`. Returns how many.
fn patch_column_orders(b: &mut [u8]) -> R<usize> {
    let mut c = Cursor { b, pos: 0 };
    let mut last = 0;
    loop {
        let (ty, id) = c.field(last)?;
        if ty == ct::STOP {
            return Ok(0);
        }
        if id == 7 && ty == ct::LIST {
            let (et, n) = c.list_header()?;
            if et != ct::STRUCT {
                return Err("column_orders is not a list of structs".into());
            }
            let mut patched = 0;
            for _ in 0..n {
                let at = c.pos;
                let (t, fid) = c.field(0)?;
                if t == ct::STRUCT && fid == 2 && c.b[at] == 0x2c {
                    c.b[at] = 0x1c;
                    patched += 1;
                }
                if t != ct::STOP {
                    c.skip(t)?;
                    let (stop, _) = c.field(fid)?;
                    if stop != ct::STOP {
                        return Err("a ColumnOrder union with two fields".into());
                    }
                }
            }
            return Ok(patched);
        }
        c.skip(ty)?;
        last = id;
    }
}

/// Declares `TYPE_DEFINED_ORDER` for the float columns of the Parquet file
/// at `path`, in place (see the module documentation).
pub fn type_defined_float_order(path: &Path) -> std::io::Result<usize> {
    let bad = |m: String| std::io::Error::new(std::io::ErrorKind::InvalidData, m);
    let mut f = std::fs::OpenOptions::new().read(true).write(true).open(path)?;
    let len = f.seek(SeekFrom::End(0))?;
    let mut tail = [0u8; 8];
    f.seek(SeekFrom::End(-8))?;
    f.read_exact(&mut tail)?;
    if &tail[4..] != b"PAR1" {
        return Err(bad("not a Parquet file".into()));
    }
    let flen = u64::from(u32::from_le_bytes([tail[0], tail[1], tail[2], tail[3]]));
    let start = len.checked_sub(8 + flen).ok_or_else(|| bad("footer longer than the file".into()))?;
    let mut footer = vec![0u8; flen as usize];
    f.seek(SeekFrom::Start(start))?;
    f.read_exact(&mut footer)?;
    let n = patch_column_orders(&mut footer).map_err(bad)?;
    if n > 0 {
        f.seek(SeekFrom::Start(start))?;
        f.write_all(&footer)?;
    }
    Ok(n)
}
