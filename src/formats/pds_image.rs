//! PDS3 image products: the label (attached at the start of the `.IMG`, or detached in a
//! `.LBL` beside it) and the image it points to.
//!
//! The reader follows `^IMAGE` — a record number (1-based, `RECORD_BYTES` each), a byte
//! offset (`n <BYTES>`, 1-based), or a file name with either (`("X.IMG", n)`) — and reads
//! the `IMAGE` object's `LINES`, `LINE_SAMPLES`, `SAMPLE_BITS` (8 or 16), `SAMPLE_TYPE`
//! (`MSB_INTEGER`, `LSB_INTEGER`, `UNSIGNED_INTEGER`, `MSB_UNSIGNED_INTEGER`,
//! `LSB_UNSIGNED_INTEGER`), `BANDS` (1 only), `LINE_PREFIX_BYTES` and
//! `LINE_SUFFIX_BYTES`. The full-scale value comes from `SAMPLE_BIT_MASK` (MER's 12-bit
//! cameras: `2#0000111111111111#`, 4095), else from the sample's bits. Every error names
//! the product and the field.

use thiserror::Error;

use super::odl::{Item, Label, Value, find};
use crate::vision::GreyImage;

/// Most bytes searched for the end of an attached label. MER labels are 13 or so records
/// of 2,048 bytes (about 27 KB); a megabyte is far beyond any.
pub const MAX_LABEL_BYTES: usize = 1 << 20;

/// An image product that could not be read.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{product}: {field}: {message}")]
pub struct ProductError {
    /// The product (its file name or `PRODUCT_ID`).
    pub product: String,
    /// The label key or part at fault.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

/// A product read: its label's text and its image.
#[derive(Debug, Clone, PartialEq)]
pub struct PdsImage {
    /// The label, up to and including `END`.
    pub label_text: String,
    /// The image (band 1).
    pub image: GreyImage,
}

/// Where `^IMAGE` points.
#[derive(Debug, Clone, PartialEq)]
struct Pointer {
    file: Option<String>,
    /// 0-based byte offset in the file that holds the image.
    offset: usize,
}

struct Ctx<'a> {
    product: &'a str,
}

impl Ctx<'_> {
    fn err<T>(&self, field: &str, message: impl Into<String>) -> Result<T, ProductError> {
        Err(ProductError {
            product: self.product.to_string(),
            field: field.to_string(),
            message: message.into(),
        })
    }
}

/// The length of an attached label: up to the end of its `END` line.
fn label_end(bytes: &[u8]) -> Option<usize> {
    let head = &bytes[..bytes.len().min(MAX_LABEL_BYTES)];
    let mut start = 0;
    while start < head.len() {
        let end = head[start..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(head.len(), |i| start + i + 1);
        let line = &head[start..end];
        let trimmed = line
            .iter()
            .copied()
            .filter(|b| !b.is_ascii_whitespace())
            .collect::<Vec<u8>>();
        if trimmed == b"END" {
            return Some(end);
        }
        start = end;
    }
    None
}

fn integer(ctx: &Ctx, items: &[Item], key: &str) -> Result<Option<i64>, ProductError> {
    match find(items, key) {
        None => Ok(None),
        Some((v, line)) => match v.as_text().and_then(|t| t.parse::<i64>().ok()) {
            Some(n) => Ok(Some(n)),
            None => ctx.err(key, format!("line {line}: not an integer")),
        },
    }
}

fn required(ctx: &Ctx, items: &[Item], key: &str) -> Result<i64, ProductError> {
    integer(ctx, items, key)?.map_or_else(|| ctx.err(key, "missing"), Ok)
}

/// A PDS based integer `r#digits#` (e.g. `2#0000111111111111#`) or a plain one.
fn based_integer(text: &str) -> Option<u64> {
    match text.split('#').collect::<Vec<_>>().as_slice() {
        [radix, digits, ""] => {
            let r = radix.parse::<u32>().ok().filter(|r| (2..=16).contains(r))?;
            u64::from_str_radix(digits, r).ok()
        }
        [plain] => plain.parse().ok(),
        _ => None,
    }
}

fn pointer(ctx: &Ctx, label: &Label, record_bytes: Option<usize>) -> Result<Pointer, ProductError> {
    const KEY: &str = "^IMAGE";
    let Some((value, line)) = label.get(KEY) else {
        return ctx.err(KEY, "missing: the label does not point to an image");
    };
    let at = |v: &Value| -> Result<usize, ProductError> {
        let Value::Scalar { text, unit, .. } = v else {
            return ctx.err(KEY, format!("line {line}: the offset is not a number"));
        };
        let n = text.parse::<usize>().ok().filter(|&n| n >= 1).map_or_else(
            || {
                ctx.err(
                    KEY,
                    format!("line {line}: offset {text:?} is not a positive integer"),
                )
            },
            Ok,
        )?;
        match unit.as_deref().map(str::to_ascii_uppercase).as_deref() {
            Some("BYTES") => Ok(n - 1),
            None | Some("RECORDS") => {
                let Some(rb) = record_bytes else {
                    return ctx.err("RECORD_BYTES", "missing, and ^IMAGE counts records");
                };
                (n - 1)
                    .checked_mul(rb)
                    .map_or_else(|| ctx.err(KEY, "the offset overflows"), Ok)
            }
            Some(u) => ctx.err(KEY, format!("line {line}: unknown unit <{u}>")),
        }
    };
    match value {
        Value::Scalar { .. } => Ok(Pointer {
            file: None,
            offset: at(value)?,
        }),
        Value::Text { text, .. } => Ok(Pointer {
            file: Some(text.clone()),
            offset: 0,
        }),
        Value::List { items, .. } => match items.as_slice() {
            [Value::Text { text, .. }] => Ok(Pointer {
                file: Some(text.clone()),
                offset: 0,
            }),
            [Value::Text { text, .. }, off] => Ok(Pointer {
                file: Some(text.clone()),
                offset: at(off)?,
            }),
            _ => ctx.err(KEY, format!("line {line}: expected (\"FILE\", offset)")),
        },
    }
}

/// Read an image product whose label is attached (a MER `.IMG`).
///
/// # Errors
/// [`ProductError`] naming `product` (the file name, say) and the field: no label, a
/// label that does not parse, a pointer to another file, an unsupported sample format, a
/// size that disagrees with the data.
pub fn read_attached(bytes: &[u8], product: &str) -> Result<PdsImage, ProductError> {
    let ctx = Ctx { product };
    let Some(end) = label_end(bytes) else {
        return ctx.err(
            "label",
            format!("no PDS3 label ending in END within the first {MAX_LABEL_BYTES} bytes"),
        );
    };
    let text = match std::str::from_utf8(&bytes[..end]) {
        Ok(t) => t,
        Err(e) => return ctx.err("label", format!("not text: {e}")),
    };
    if !super::looks_like_label(text) {
        return ctx.err("PDS_VERSION_ID", "missing: not a PDS3 label");
    }
    let label = Label::parse(text).or_else(|e| ctx.err("label", e.to_string()))?;
    let record_bytes = record_bytes(&ctx, &label)?;
    let p = pointer(&ctx, &label, record_bytes)?;
    if p.file.is_some() {
        return ctx.err(
            "^IMAGE",
            "points to another file: read it with its detached label",
        );
    }
    if let (Some(rb), Some(records)) = (record_bytes, integer(&ctx, &label.items, "FILE_RECORDS")?)
    {
        let expected = usize::try_from(records)
            .ok()
            .and_then(|r| r.checked_mul(rb));
        if expected != Some(bytes.len()) {
            return ctx.err(
                "FILE_RECORDS",
                format!(
                    "{records} records of {rb} bytes disagree with the file's {} bytes",
                    bytes.len()
                ),
            );
        }
    }
    let image = image(&ctx, &label, bytes, p.offset, true)?;
    Ok(PdsImage {
        label_text: text.to_string(),
        image,
    })
}

/// Read an image product from a detached label and the data file it points to.
///
/// # Errors
/// As [`read_attached`].
pub fn read_detached(
    label_text: &str,
    data: &[u8],
    product: &str,
) -> Result<PdsImage, ProductError> {
    let ctx = Ctx { product };
    if !super::looks_like_label(label_text) {
        return ctx.err("PDS_VERSION_ID", "missing: not a PDS3 label");
    }
    let label = Label::parse(label_text).or_else(|e| ctx.err("label", e.to_string()))?;
    let record_bytes = record_bytes(&ctx, &label)?;
    let p = pointer(&ctx, &label, record_bytes)?;
    let image = image(&ctx, &label, data, p.offset, false)?;
    Ok(PdsImage {
        label_text: label_text.to_string(),
        image,
    })
}

fn record_bytes(ctx: &Ctx, label: &Label) -> Result<Option<usize>, ProductError> {
    match integer(ctx, &label.items, "RECORD_BYTES")? {
        None => Ok(None),
        Some(n) if n >= 1 => Ok(usize::try_from(n).ok()),
        Some(n) => ctx.err("RECORD_BYTES", format!("{n} is not positive")),
    }
}

#[derive(Clone, Copy)]
enum Order {
    Big,
    Little,
}

fn image(
    ctx: &Ctx,
    label: &Label,
    data: &[u8],
    offset: usize,
    attached: bool,
) -> Result<GreyImage, ProductError> {
    let Some((obj, _)) = label.block("IMAGE") else {
        return ctx.err("IMAGE", "missing: the label has no IMAGE object");
    };
    let dim = |key: &str| -> Result<usize, ProductError> {
        let n = required(ctx, obj, key)?;
        match usize::try_from(n) {
            Ok(n) if (1..=crate::vision::MAX_SIDE_PX).contains(&n) => Ok(n),
            _ => ctx.err(
                key,
                format!("{n} is not in 1 to {}", crate::vision::MAX_SIDE_PX),
            ),
        }
    };
    let lines = dim("LINES")?;
    let samples = dim("LINE_SAMPLES")?;
    let bands = integer(ctx, obj, "BANDS")?.unwrap_or(1);
    if bands != 1 {
        return ctx.err(
            "BANDS",
            format!("{bands} bands; only single-band images are read"),
        );
    }
    let bits = required(ctx, obj, "SAMPLE_BITS")?;
    let bytes_per = match bits {
        8 => 1,
        16 => 2,
        other => return ctx.err("SAMPLE_BITS", format!("{other}; only 8 and 16 are read")),
    };
    let sample_type = find(obj, "SAMPLE_TYPE")
        .and_then(|(v, _)| v.as_text())
        .map(str::to_ascii_uppercase);
    let (order, signed) = match sample_type.as_deref() {
        Some("MSB_INTEGER" | "SUN_INTEGER" | "MAC_INTEGER" | "INTEGER") => (Order::Big, true),
        Some("LSB_INTEGER" | "PC_INTEGER" | "VAX_INTEGER") => (Order::Little, true),
        Some("UNSIGNED_INTEGER" | "MSB_UNSIGNED_INTEGER" | "SUN_UNSIGNED_INTEGER") => {
            (Order::Big, false)
        }
        Some("LSB_UNSIGNED_INTEGER" | "PC_UNSIGNED_INTEGER" | "VAX_UNSIGNED_INTEGER") => {
            (Order::Little, false)
        }
        Some(other) => return ctx.err("SAMPLE_TYPE", format!("{other} is not read")),
        None => return ctx.err("SAMPLE_TYPE", "missing"),
    };
    let extra = |key: &str| -> Result<usize, ProductError> {
        let n = integer(ctx, obj, key)?.unwrap_or(0);
        match usize::try_from(n) {
            Ok(n) if n <= 1 << 20 => Ok(n),
            _ => ctx.err(key, format!("{n} is not in 0 to 1048576")),
        }
    };
    let prefix = extra("LINE_PREFIX_BYTES")?;
    let suffix = extra("LINE_SUFFIX_BYTES")?;
    let line_bytes = prefix + samples * bytes_per + suffix;
    let needed = lines * line_bytes;
    let Some(end) = offset.checked_add(needed) else {
        return ctx.err("^IMAGE", "the offset overflows");
    };
    if data.len() < end {
        return ctx.err(
            "LINES",
            format!(
                "truncated: {lines} lines of {line_bytes} bytes from byte {offset} need {end} bytes, the data has {}",
                data.len()
            ),
        );
    }
    if !attached && offset == 0 && data.len() > end {
        return ctx.err(
            "LINES",
            format!(
                "{lines} lines of {line_bytes} bytes disagree with the data file's {} bytes",
                data.len()
            ),
        );
    }
    let full_scale = match find(obj, "SAMPLE_BIT_MASK") {
        Some((v, line)) => match v.as_text().and_then(based_integer) {
            Some(m) if m > 0 && m < (1 << bits) => m as f32,
            _ => {
                return ctx.err(
                    "SAMPLE_BIT_MASK",
                    format!("line {line}: not a mask within {bits} bits"),
                );
            }
        },
        None if signed => ((1u32 << (bits - 1)) - 1) as f32,
        None => ((1u32 << bits) - 1) as f32,
    };
    let mut pixels = Vec::with_capacity(lines * samples);
    for l in 0..lines {
        let row = &data[offset + l * line_bytes + prefix..][..samples * bytes_per];
        match (bytes_per, order, signed) {
            (1, _, false) => pixels.extend(row.iter().map(|&b| f32::from(b))),
            (1, _, true) => pixels.extend(row.iter().map(|&b| f32::from(b as i8))),
            (_, o, s) => pixels.extend(row.chunks_exact(2).map(|c| {
                let raw = match o {
                    Order::Big => [c[0], c[1]],
                    Order::Little => [c[1], c[0]],
                };
                if s {
                    f32::from(i16::from_be_bytes(raw))
                } else {
                    f32::from(u16::from_be_bytes(raw))
                }
            })),
        }
    }
    GreyImage::new(samples, lines, pixels, full_scale).or_else(|e| ctx.err("IMAGE", e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn based_integers_read_as_pds_writes_them() {
        assert_eq!(based_integer("2#0000111111111111#"), Some(4095));
        assert_eq!(based_integer("16#FF#"), Some(255));
        assert_eq!(based_integer("12"), Some(12));
        assert_eq!(based_integer("2#12#"), None);
        assert_eq!(based_integer("1#0#"), None);
    }

    #[test]
    fn the_label_ends_at_its_end_line() {
        let b = b"PDS_VERSION_ID = PDS3\r\nX = 1\r\nEND\r\n\x00\x01ENDING";
        assert_eq!(label_end(b), Some(b.len() - 8));
        assert_eq!(label_end(b"PDS_VERSION_ID = PDS3\nEND_OBJECT = X\n"), None);
    }
}
