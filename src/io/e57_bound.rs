//! What a hostile E57 file can make the `e57` crate allocate, worked out from the file's own
//! bytes before the crate is given them, and refused when it exceeds the reader's share of the
//! memory budget ([`super::read_budget`]: a quarter of `--memory`).
//!
//! The crate trusts the file in two places:
//!
//! ```text
//! XML section      read whole (up to 50 MiB), then parsed by roxmltree into one node per
//!                  element and one record per attribute: memory ≈ 2 × its bytes + 64 B a
//!                  node + 48 B an attribute (DTDs, and so entity bombs, are refused by
//!                  roxmltree; nesting depth costs a stack entry on the heap, not recursion)
//! point packets    each data packet holds one buffer per field of the prototype (u16 sizes);
//!                  the crate unpacks every buffer into a queue of 16-byte values, makes the
//!                  points that all queues can complete, and keeps the rest. A field of 0 bits
//!                  (an integer whose minimum equals its maximum) is filled up to the shortest
//!                  other queue: with no other field, without end. Queues that one packet after
//!                  another leaves unbalanced grow with the file.
//! ```
//!
//! [`xml_cost`] bounds the first from the header and the XML's bytes; [`decode_cost`] walks the
//! packet headers of every scan (a few bytes per 64 KiB packet) as the crate will read them, and
//! gives the largest amount its queues and point buffers hold at once. Neither reads more than
//! headers and the XML, and neither allocates in proportion to what the file claims.

use e57::{PointCloud, RecordDataType};

/// Bytes of an E57 page: 1020 of data, then a CRC.
const PAGE: u64 = 1024;
/// Data bytes of a page.
const PAYLOAD: u64 = PAGE - 4;

/// roxmltree's bytes per node and per attribute (its `NodeData` and `AttributeData`, rounded up).
const XML_NODE_BYTES: u64 = 64;
const XML_ATTRIBUTE_BYTES: u64 = 48;

/// The crate's largest XML section.
const MAX_XML: u64 = 50 << 20;

/// The file offset of logical (checksum-free) byte `l`, `None` beyond what a u64 holds (a
/// hostile offset).
fn physical(l: u64) -> Option<u64> {
    (l / PAYLOAD).checked_mul(PAGE)?.checked_add(l % PAYLOAD)
}

/// The logical offset of file offset `p` (as the crate's `seek_physical` takes it).
fn logical(p: u64) -> u64 {
    p - p / PAGE * 4
}

/// `N` logical bytes at logical offset `l` of `file`, or `None` past its end.
fn read<const N: usize>(file: &[u8], l: u64) -> Option<[u8; N]> {
    let mut out = [0u8; N];
    for (k, b) in out.iter_mut().enumerate() {
        let at = physical(l.checked_add(k as u64)?)?;
        *b = *file.get(usize::try_from(at).ok()?)?;
    }
    Some(out)
}

fn u16_at(b: &[u8], at: usize) -> u64 {
    u64::from(u16::from_le_bytes([b[at], b[at + 1]]))
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().expect("invariant: 8 bytes"))
}

/// What parsing the XML section of `file` costs, in bytes, or why it cannot be read: its range
/// beyond the end of the file (`Err` with the message). `None` when the header is too short or
/// not of 1024-byte pages (the crate says what is wrong then).
pub(crate) fn xml_cost(file: &[u8]) -> Option<Result<XmlCost, String>> {
    let h = file.get(..48)?;
    if u64_at(h, 40) != PAGE {
        return None;
    }
    let (at, len) = (u64_at(h, 24), u64_at(h, 32));
    if len > MAX_XML {
        return None; // the crate refuses it before allocating
    }
    let start = logical(at);
    let end = start
        .checked_add(len)
        .and_then(physical)
        .unwrap_or(u64::MAX);
    if at >= file.len() as u64 || end > file.len() as u64 {
        return Some(Err(format!(
            "its XML section ({len} bytes at offset {at}) runs past the end of the file ({} bytes): truncated or a lying header",
            file.len()
        )));
    }
    // Counted over the section's file bytes: the checksums between its pages can only add a
    // few to the counts, which are upper bounds anyway.
    let span = &file[at as usize..end as usize];
    let count = |c: u8| span.iter().filter(|&&b| b == c).count() as u64;
    let nodes = count(b'<').min(len / 4);
    let attributes = count(b'=').min(len / 5);
    Some(Ok(XmlCost {
        bytes: len,
        elements: nodes,
        cost: 2 * len + nodes * XML_NODE_BYTES + attributes * XML_ATTRIBUTE_BYTES,
    }))
}

/// The XML section's size and what parsing it holds.
#[derive(Debug, Clone, Copy)]
pub(crate) struct XmlCost {
    pub(crate) bytes: u64,
    pub(crate) elements: u64,
    pub(crate) cost: u64,
}

/// Bits a value of `t` takes in a packet's buffer (as the crate unpacks it).
fn bits(t: &RecordDataType) -> u64 {
    let span = |min: i64, max: i64| {
        let r = i128::from(max) - i128::from(min);
        if r > 0 {
            u64::from(r.ilog2()) + 1
        } else {
            0
        }
    };
    match *t {
        RecordDataType::Single { .. } => 32,
        RecordDataType::Double { .. } => 64,
        RecordDataType::ScaledInteger { min, max, .. } | RecordDataType::Integer { min, max } => {
            span(min, max)
        }
    }
}

/// The most bytes the crate holds at once while it decodes scan `pc` of `file` (its value
/// queues, twice for their growth, and its point buffers), or why it would not stop: every
/// field of 0 bits.
pub(crate) fn decode_cost(file: &[u8], pc: &PointCloud) -> Result<u64, String> {
    let value = std::mem::size_of::<e57::RecordValue>() as u64;
    let point = std::mem::size_of::<e57::Point>() as u64;
    let bits: Vec<u64> = pc.prototype.iter().map(|r| bits(&r.data_type)).collect();
    if bits.is_empty() {
        return Ok(0);
    }
    if bits.iter().all(|&b| b == 0) {
        return Err(
            "every field of its points is a constant (0 bits), so no packet says how many points it holds"
                .into(),
        );
    }
    let n = bits.len();
    // The section header: its data's file offset at 16.
    let Some(section) = read::<32>(file, logical(pc.file_offset)) else {
        return Ok(0);
    };
    let mut at = logical(u64_at(&section, 16));
    let mut stream_bits = vec![0u64; n];
    let mut sizes = vec![0u8; 2 * n];
    // Values unpacked per field so far; points made (values taken from every queue) so far.
    let (mut made, mut peak) = (0u64, 0u64);
    while made < pc.records {
        let Some([kind]) = read::<1>(file, at) else {
            break;
        };
        match kind {
            0 => {
                let Some(h) = read::<15>(file, at.saturating_add(1)) else {
                    break;
                };
                at = at.saturating_add(16 + u16_at(&h, 1) + 1);
            }
            2 => {
                let Some(h) = read::<3>(file, at.saturating_add(1)) else {
                    break;
                };
                at = at.saturating_add(4 + u16_at(&h, 1) + 1);
            }
            1 => {
                let Some(h) = read::<5>(file, at.saturating_add(1)) else {
                    break;
                };
                if u16_at(&h, 3) as usize != n {
                    break; // the crate stops here with an error
                }
                for (k, b) in sizes.iter_mut().enumerate() {
                    let Some([v]) = read::<1>(file, at.saturating_add(6 + k as u64)) else {
                        return Ok(peak);
                    };
                    *b = v;
                }
                let mut body = 0;
                for (i, s) in stream_bits.iter_mut().enumerate() {
                    let len = u16_at(&sizes, 2 * i);
                    body += len;
                    *s = s.saturating_add(8 * len);
                }
                at = at.saturating_add(6 + 2 * n as u64 + body);
                // Values unpacked per field; a constant field's queue is filled to the shortest.
                let unpacked: Vec<Option<u64>> = stream_bits
                    .iter()
                    .zip(&bits)
                    .map(|(s, &b)| s.checked_div(b))
                    .collect();
                let complete = unpacked.iter().flatten().copied().min().unwrap_or(0);
                let queued = unpacked
                    .iter()
                    .map(|v| v.unwrap_or(complete) - made)
                    .fold(0u64, u64::saturating_add);
                let new_points = complete - made;
                let held = queued
                    .saturating_mul(2)
                    .saturating_mul(value)
                    .saturating_add(new_points.saturating_mul(2 * point));
                peak = peak.max(held);
                made = complete;
            }
            _ => break,
        }
        at = at.div_ceil(4).saturating_mul(4);
    }
    Ok(peak)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn logical_and_physical_offsets_invert() {
        for l in [0, 1, 1019, 1020, 1021, 5000, 1 << 40] {
            assert_eq!(logical(physical(l).unwrap()), l);
        }
        assert_eq!(physical(1020), Some(1024));
        assert_eq!(physical(u64::MAX), None);
        assert_eq!(logical(1024), 1020);
    }

    #[test]
    fn bits_of_integer_ranges() {
        let int = |min, max| RecordDataType::Integer { min, max };
        assert_eq!(bits(&int(0, 0)), 0);
        assert_eq!(bits(&int(0, 1)), 1);
        assert_eq!(bits(&int(0, 255)), 8);
        assert_eq!(bits(&int(-2048, 2047)), 12);
        assert_eq!(bits(&int(i64::MIN, i64::MAX)), 64);
    }
}
