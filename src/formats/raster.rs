//! Plain grey images for the lab and for tests: PNG and TIFF, 8 or 16 bits per pixel, one
//! channel, through the `png` and `tiff` crates of the image-rs project. Colour, palette,
//! alpha and float images are refused by name: a fiducial's pixels must be the sensor's,
//! not a conversion's. The full-scale value (what a saturated pixel reads) is the PNG's
//! significant bits (`sBIT`) or the TIFF's `MaxSampleValue` when the file gives them — a
//! 12-bit camera's image in a 16-bit file saturates at 4,095 — and otherwise 255 or
//! 65,535. The writers record it the same way.

use std::io::Cursor;

use thiserror::Error;

use crate::vision::{GreyImage, MAX_SIDE_PX};

/// Most bytes a decoder may allocate: one 8,192² image of 16 bits, twice.
const MAX_DECODE_BYTES: usize = 2 * MAX_SIDE_PX * MAX_SIDE_PX * 2;

/// The kinds of raster read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RasterKind {
    /// PNG.
    Png,
    /// TIFF (baseline, uncompressed, LZW or Deflate).
    Tiff,
}

/// A raster that could not be read or written.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{product}: {message}")]
pub struct RasterError {
    /// The file or part at fault.
    pub product: String,
    /// What is wrong.
    pub message: String,
}

fn fail<T>(product: &str, message: impl Into<String>) -> Result<T, RasterError> {
    Err(RasterError {
        product: product.to_string(),
        message: message.into(),
    })
}

/// The kind of raster `bytes` start like, if any.
pub fn sniff(bytes: &[u8]) -> Option<RasterKind> {
    if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        Some(RasterKind::Png)
    } else if bytes.starts_with(b"II*\0") || bytes.starts_with(b"MM\0*") {
        Some(RasterKind::Tiff)
    } else {
        None
    }
}

fn check_size(product: &str, w: u32, h: u32) -> Result<(usize, usize), RasterError> {
    let (w, h) = (w as usize, h as usize);
    if w == 0 || h == 0 || w > MAX_SIDE_PX || h > MAX_SIDE_PX {
        return fail(
            product,
            format!("{w} × {h} pixels: each side must be 1 to {MAX_SIDE_PX}"),
        );
    }
    Ok((w, h))
}

/// Read a PNG or TIFF grey image.
///
/// # Errors
/// [`RasterError`] naming `product`: not PNG or TIFF, not one grey channel of 8 or 16
/// bits, a size beyond [`MAX_SIDE_PX`], or data the decoder refuses (truncated, corrupt).
pub fn read(bytes: &[u8], product: &str) -> Result<GreyImage, RasterError> {
    match sniff(bytes) {
        Some(RasterKind::Png) => read_png(bytes, product),
        Some(RasterKind::Tiff) => read_tiff(bytes, product),
        None => fail(product, "neither PNG nor TIFF (nor a PDS3 product)"),
    }
}

fn read_png(bytes: &[u8], product: &str) -> Result<GreyImage, RasterError> {
    let mut d = png::Decoder::new_with_limits(
        Cursor::new(bytes),
        png::Limits {
            bytes: MAX_DECODE_BYTES,
        },
    );
    d.set_transformations(png::Transformations::IDENTITY);
    let mut reader = d
        .read_info()
        .or_else(|e| fail(product, format!("PNG: {e}")))?;
    let info = reader.info();
    let (w, h) = check_size(product, info.width, info.height)?;
    let (color, depth) = (info.color_type, info.bit_depth);
    if color != png::ColorType::Grayscale {
        return fail(
            product,
            format!("PNG colour type {color:?}: only one grey channel is read"),
        );
    }
    let sixteen = match depth {
        png::BitDepth::Eight => false,
        png::BitDepth::Sixteen => true,
        other => {
            return fail(
                product,
                format!("PNG of {other:?} bits: only 8 and 16 are read"),
            );
        }
    };
    let Some(size) = reader.output_buffer_size() else {
        return fail(product, "PNG: the image is too large");
    };
    let bits = if sixteen { 16 } else { 8 };
    let significant = info
        .sbit
        .as_ref()
        .and_then(|b| b.first().copied())
        .filter(|&b| (1..=bits).contains(&b));
    let mut buf = vec![0u8; size];
    let frame = reader
        .next_frame(&mut buf)
        .or_else(|e| fail(product, format!("PNG: {e}")))?;
    let line = frame.line_size;
    let mut pixels = Vec::with_capacity(w * h);
    for row in buf.chunks_exact(line).take(h) {
        if sixteen {
            pixels.extend(
                row.chunks_exact(2)
                    .take(w)
                    .map(|c| f32::from(u16::from_be_bytes([c[0], c[1]]))),
            );
        } else {
            pixels.extend(row.iter().take(w).map(|&b| f32::from(b)));
        }
    }
    let full = f32::from(u16::MAX >> (16 - significant.unwrap_or(bits)));
    GreyImage::new(w, h, pixels, full).or_else(|e| fail(product, e.to_string()))
}

fn read_tiff(bytes: &[u8], product: &str) -> Result<GreyImage, RasterError> {
    let t = |e: tiff::TiffError| RasterError {
        product: product.to_string(),
        message: format!("TIFF: {e}"),
    };
    let mut limits = tiff::decoder::Limits::default();
    limits.decoding_buffer_size = MAX_DECODE_BYTES;
    let mut d = tiff::decoder::Decoder::new(Cursor::new(bytes))
        .map_err(t)?
        .with_limits(limits);
    let (w, h) = d.dimensions().map_err(t)?;
    let (w, h) = check_size(product, w, h)?;
    let color = d.colortype().map_err(t)?;
    let max = match color {
        tiff::ColorType::Gray(8) => 255,
        tiff::ColorType::Gray(16) => 65535,
        other => {
            return fail(
                product,
                format!(
                    "TIFF colour type {other:?}: only one grey channel of 8 or 16 bits is read"
                ),
            );
        }
    };
    let full = match d
        .find_tag_unsigned::<u32>(tiff::tags::Tag::MaxSampleValue)
        .map_err(t)?
    {
        Some(m) if (1..=max).contains(&m) => m as f32,
        _ => max as f32,
    };
    let pixels: Vec<f32> = match d.read_image().map_err(t)? {
        tiff::decoder::DecodingResult::U8(v) => v.into_iter().map(f32::from).collect(),
        tiff::decoder::DecodingResult::U16(v) => v.into_iter().map(f32::from).collect(),
        _ => return fail(product, "TIFF: samples are not unsigned integers"),
    };
    GreyImage::new(w, h, pixels, full).or_else(|e| fail(product, e.to_string()))
}

/// Bits per pixel of a written image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Depth {
    /// 0 to 255.
    Eight,
    /// 0 to 65,535.
    Sixteen,
}

/// The significant bits of an image's full scale, when it is `2^k − 1` below the
/// depth's own.
fn significant_bits(image: &GreyImage, depth: Depth) -> Option<u8> {
    let bits = match depth {
        Depth::Eight => 8,
        Depth::Sixteen => 16,
    };
    (1..bits).find(|&k| f32::from(u16::MAX >> (16 - k)) == image.full_scale_dn())
}

fn quantized(image: &GreyImage, depth: Depth) -> Vec<u16> {
    let max = match depth {
        Depth::Eight => 255.0,
        Depth::Sixteen => 65535.0,
    };
    image
        .pixels()
        .iter()
        .map(|&v| f64::from(v).round().clamp(0.0, max) as u16)
        .collect()
}

/// Write a grey PNG (values rounded and clamped to the depth's range).
///
/// # Errors
/// [`RasterError`] when the encoder fails.
pub fn write_png(image: &GreyImage, depth: Depth) -> Result<Vec<u8>, RasterError> {
    let mut out = Vec::new();
    let (w, h) = (image.width() as u32, image.height() as u32);
    let mut e = png::Encoder::new(&mut out, w, h);
    e.set_color(png::ColorType::Grayscale);
    let values = quantized(image, depth);
    let data: Vec<u8> = match depth {
        Depth::Eight => {
            e.set_depth(png::BitDepth::Eight);
            values.iter().map(|&v| v as u8).collect()
        }
        Depth::Sixteen => {
            e.set_depth(png::BitDepth::Sixteen);
            values.iter().flat_map(|v| v.to_be_bytes()).collect()
        }
    };
    let enc = |e: png::EncodingError| RasterError {
        product: "PNG".into(),
        message: e.to_string(),
    };
    let mut writer = e.write_header().map_err(enc)?;
    if let Some(k) = significant_bits(image, depth) {
        writer.write_chunk(png::chunk::sBIT, &[k]).map_err(enc)?;
    }
    writer.write_image_data(&data).map_err(enc)?;
    writer.finish().map_err(enc)?;
    Ok(out)
}

/// Write a grey, uncompressed TIFF.
///
/// # Errors
/// [`RasterError`] when the encoder fails.
pub fn write_tiff(image: &GreyImage, depth: Depth) -> Result<Vec<u8>, RasterError> {
    let mut out = Cursor::new(Vec::new());
    let (w, h) = (image.width() as u32, image.height() as u32);
    let values = quantized(image, depth);
    let enc = |e: tiff::TiffError| RasterError {
        product: "TIFF".into(),
        message: e.to_string(),
    };
    let max = significant_bits(image, depth).map(|k| u16::MAX >> (16 - k));
    let mut t = tiff::encoder::TiffEncoder::new(&mut out).map_err(enc)?;
    match depth {
        Depth::Eight => {
            let v: Vec<u8> = values.iter().map(|&v| v as u8).collect();
            let mut img = t
                .new_image::<tiff::encoder::colortype::Gray8>(w, h)
                .map_err(enc)?;
            if let Some(m) = max {
                img.encoder()
                    .write_tag(tiff::tags::Tag::MaxSampleValue, m)
                    .map_err(enc)?;
            }
            img.write_data(&v).map_err(enc)?;
        }
        Depth::Sixteen => {
            let mut img = t
                .new_image::<tiff::encoder::colortype::Gray16>(w, h)
                .map_err(enc)?;
            if let Some(m) = max {
                img.encoder()
                    .write_tag(tiff::tags::Tag::MaxSampleValue, m)
                    .map_err(enc)?;
            }
            img.write_data(&values).map_err(enc)?;
        }
    }
    Ok(out.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(w: usize, h: usize, full: f32) -> GreyImage {
        let px = (0..w * h)
            .map(|i| (i * 257 % 65536) as f32 % (full + 1.0))
            .collect();
        GreyImage::new(w, h, px, full).expect("image")
    }

    #[test]
    fn png_and_tiff_round_trip_8_and_16_bits_exactly() {
        for (depth, full) in [(Depth::Eight, 255.0), (Depth::Sixteen, 65535.0)] {
            let img = ramp(7, 5, full);
            for (kind, bytes) in [
                (RasterKind::Png, write_png(&img, depth).expect("png")),
                (RasterKind::Tiff, write_tiff(&img, depth).expect("tiff")),
            ] {
                assert_eq!(sniff(&bytes), Some(kind));
                let back = read(&bytes, "t").expect("reads");
                assert_eq!(back, img, "{kind:?} {depth:?}");
            }
        }
    }

    #[test]
    fn a_12_bit_image_in_a_16_bit_file_keeps_its_full_scale() {
        let img = ramp(9, 4, 4095.0);
        for bytes in [
            write_png(&img, Depth::Sixteen).expect("png"),
            write_tiff(&img, Depth::Sixteen).expect("tiff"),
        ] {
            let back = read(&bytes, "t").expect("reads");
            assert_eq!(back.full_scale_dn(), 4095.0);
            assert_eq!(back, img);
        }
    }

    #[test]
    fn truncated_and_foreign_files_name_the_product() {
        let img = ramp(16, 16, 65535.0);
        let png = write_png(&img, Depth::Sixteen).expect("png");
        let e = read(&png[..png.len() / 2], "left.png").expect_err("truncated");
        assert_eq!(e.product, "left.png");
        let tif = write_tiff(&img, Depth::Sixteen).expect("tiff");
        assert!(read(&tif[..tif.len() / 2], "l.tif").is_err());
        assert!(read(b"GIF89a....", "x.gif").is_err());
    }
}
