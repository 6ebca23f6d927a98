//! Image products in: PDS3 products with attached and detached labels, in every sample
//! layout the reader claims, rebuilt around a real Opportunity label; PNG and TIFF; and
//! malformed, truncated and inconsistent products refused naming the product and the
//! field.

use std::path::Path;

use epec::formats::pds_image::{read_attached, read_detached};
use epec::formats::raster::{self, Depth};
use epec::vision::GreyImage;

const HAZCAM_SOL_4000: &str = "1F483288473EFFCMUFP1214L0M1";

fn real_label() -> String {
    std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/pds")
            .join(format!("{HAZCAM_SOL_4000}.lbl")),
    )
    .expect("label")
}

/// A pattern in which every pixel differs from its neighbours, so a byte-order, offset or
/// prefix mistake cannot go unseen: value `(7·s + 13·l) mod 4096`.
fn pattern(w: usize, h: usize) -> Vec<u16> {
    (0..h)
        .flat_map(|l| (0..w).map(move |s| ((7 * s + 13 * l) % 4096) as u16))
        .collect()
}

/// The real MER product layout: 13 label records of 2,048 bytes, a VICAR header in
/// records 14–20, the 1024 × 1024 MSB 16-bit image from record 21, 1,044 records in all.
pub fn mer_product(label: &str, image: &[u16]) -> Vec<u8> {
    let mut out = label.as_bytes().to_vec();
    assert!(out.len() <= 13 * 2048, "the label fits its records");
    out.resize(20 * 2048, b' ');
    for v in image {
        out.extend_from_slice(&v.to_be_bytes());
    }
    out
}

#[test]
fn a_mer_product_rebuilt_around_a_real_label_reads_pixel_for_pixel() {
    let px = pattern(1024, 1024);
    let bytes = mer_product(&real_label(), &px);
    assert_eq!(bytes.len(), 1044 * 2048, "FILE_RECORDS × RECORD_BYTES");
    let p = read_attached(&bytes, "P.IMG").expect("reads");
    assert_eq!((p.image.width(), p.image.height()), (1024, 1024));
    // SAMPLE_BIT_MASK = 2#0000111111111111#: MER's 12 bits.
    assert_eq!(p.image.full_scale_dn(), 4095.0);
    for (s, l) in [(0, 0), (1, 0), (0, 1), (1023, 0), (517, 333), (1023, 1023)] {
        let want = ((7 * s + 13 * l) % 4096) as f32;
        assert_eq!(p.image.get(s as i64, l as i64), Some(want), "({s}, {l})");
    }
    // The label read is the one written, and it still parses as a MER label.
    let label = epec::formats::mer_label::MerLabel::parse(&p.label_text).expect("label");
    assert_eq!(label.sol, 4000);
}

#[test]
fn a_truncated_or_padded_mer_product_is_refused_naming_the_product_and_field() {
    let bytes = mer_product(&real_label(), &pattern(1024, 1024));
    let e = read_attached(&bytes[..bytes.len() - 2048], "CUT.IMG").expect_err("short");
    assert_eq!(
        (e.product.as_str(), e.field.as_str()),
        ("CUT.IMG", "FILE_RECORDS"),
        "{e}"
    );
    // The file-record count right, but the image's lines disagreeing with the data.
    let label = real_label().replacen(
        "FILE_RECORDS                      = 1044",
        "FILE_RECORDS                      = 1043",
        1,
    );
    let short = mer_product(&label, &pattern(1024, 1023));
    let e = read_attached(&short, "SHORT.IMG").expect_err("lines disagree");
    assert_eq!(e.field, "LINES", "{e}");
    assert!(e.message.contains("truncated"), "{e}");
    let mut extra = bytes.clone();
    extra.extend_from_slice(&[0; 2048]);
    assert_eq!(
        read_attached(&extra, "PAD.IMG").expect_err("padded").field,
        "FILE_RECORDS"
    );
    assert_eq!(
        read_attached(b"\x89PNG....", "X")
            .expect_err("no label")
            .field,
        "label"
    );
}

/// A small product of the given layout, attached or as (label, data).
fn small(sample_type: &str, bits: u32, prefix: usize, suffix: usize, pointer: &str) -> String {
    format!(
        "PDS_VERSION_ID = PDS3\r\nRECORD_TYPE = FIXED_LENGTH\r\nRECORD_BYTES = 64\r\n^IMAGE = {pointer}\r\nOBJECT = IMAGE\r\n  LINES = 3\r\n  LINE_SAMPLES = 5\r\n  SAMPLE_TYPE = {sample_type}\r\n  SAMPLE_BITS = {bits}\r\n  BANDS = 1\r\n  LINE_PREFIX_BYTES = {prefix}\r\n  LINE_SUFFIX_BYTES = {suffix}\r\nEND_OBJECT = IMAGE\r\nEND\r\n"
    )
}

fn data(values: &[i32], bits: u32, big: bool, prefix: usize, suffix: usize) -> Vec<u8> {
    let mut out = Vec::new();
    for row in values.chunks(5) {
        out.extend(std::iter::repeat_n(0xAB, prefix));
        for &v in row {
            match (bits, big) {
                (8, _) => out.push(v as u8),
                (_, true) => out.extend_from_slice(&(v as u16).to_be_bytes()),
                (_, false) => out.extend_from_slice(&(v as u16).to_le_bytes()),
            }
        }
        out.extend(std::iter::repeat_n(0xCD, suffix));
    }
    out
}

#[test]
fn every_sample_layout_reads_the_same_values_attached_and_detached() {
    let cases: [(&str, u32, bool, &[i32]); 5] = [
        ("MSB_INTEGER", 16, true, &[-300, -1, 0, 1, 4095]),
        ("LSB_INTEGER", 16, false, &[-300, -1, 0, 1, 4095]),
        ("UNSIGNED_INTEGER", 16, true, &[0, 1, 255, 256, 65535]),
        ("LSB_UNSIGNED_INTEGER", 16, false, &[0, 1, 255, 256, 65535]),
        ("MSB_UNSIGNED_INTEGER", 8, true, &[0, 1, 127, 128, 255]),
    ];
    for (ty, bits, big, row) in cases {
        let reversed: Vec<i32> = row.iter().rev().copied().collect();
        let values: Vec<i32> = [row, reversed.as_slice(), row].concat();
        for (prefix, suffix) in [(0, 0), (3, 5)] {
            let d = data(&values, bits, big, prefix, suffix);
            // Attached: the label in whole 64-byte records, the image in the next (a
            // one-digit record number either way, so the label's length is known first).
            let records = small(ty, bits, prefix, suffix, "1").len().div_ceil(64);
            assert!(records < 9);
            let mut attached =
                small(ty, bits, prefix, suffix, &(records + 1).to_string()).into_bytes();
            attached.resize(records * 64, b' ');
            attached.extend_from_slice(&d);
            let a = read_attached(&attached, "A.IMG").unwrap_or_else(|e| panic!("{ty}: {e}"));
            let want: Vec<f32> = values.iter().map(|&v| v as f32).collect();
            assert_eq!(
                a.image.pixels(),
                want.as_slice(),
                "{ty} attached {prefix}/{suffix}"
            );
            let detached = small(ty, bits, prefix, suffix, "(\"A.IMG\", 1)");
            let b = read_detached(&detached, &d, "A.LBL").unwrap_or_else(|e| panic!("{ty}: {e}"));
            assert_eq!(
                b.image.pixels(),
                want.as_slice(),
                "{ty} detached {prefix}/{suffix}"
            );
            // The bytes <BYTES> form of the pointer, 1-based.
            let bytes_form = small(ty, bits, prefix, suffix, "(\"A.IMG\", 1 <BYTES>)");
            assert_eq!(
                read_detached(&bytes_form, &d, "A.LBL")
                    .expect("bytes")
                    .image
                    .pixels(),
                want.as_slice()
            );
            // A data file one line short is truncated; one with extra bytes disagrees.
            let e = read_detached(&detached, &d[..d.len() - 1], "A.LBL").expect_err("short");
            assert_eq!(
                (e.product.as_str(), e.field.as_str()),
                ("A.LBL", "LINES"),
                "{e}"
            );
            let mut long = d.clone();
            long.push(0);
            assert_eq!(
                read_detached(&detached, &long, "A.LBL")
                    .expect_err("long")
                    .field,
                "LINES"
            );
        }
    }
}

#[test]
fn unsupported_and_malformed_image_objects_name_their_field() {
    let ok = small("MSB_INTEGER", 16, 0, 0, "(\"A.IMG\", 1)");
    let d = vec![0u8; 30];
    assert!(read_detached(&ok, &d, "A").is_ok());
    for (from, to, field) in [
        ("SAMPLE_BITS = 16", "SAMPLE_BITS = 12", "SAMPLE_BITS"),
        (
            "SAMPLE_TYPE = MSB_INTEGER",
            "SAMPLE_TYPE = IEEE_REAL",
            "SAMPLE_TYPE",
        ),
        ("BANDS = 1", "BANDS = 3", "BANDS"),
        ("LINES = 3", "LINES = 0", "LINES"),
        ("LINES = 3", "LINES = three", "LINES"),
        ("LINE_SAMPLES = 5", "LINE_SAMPLES = 99999", "LINE_SAMPLES"),
        (
            "^IMAGE = (\"A.IMG\", 1)",
            "^IMAGE = (\"A.IMG\", 0)",
            "^IMAGE",
        ),
        (
            "^IMAGE = (\"A.IMG\", 1)",
            "^IMAGE = (\"A.IMG\", 2 <PARSECS>)",
            "^IMAGE",
        ),
        ("^IMAGE = (\"A.IMG\", 1)\r\n", "", "^IMAGE"),
        ("OBJECT = IMAGE", "OBJECT = TABLE", "IMAGE"),
    ] {
        assert!(ok.contains(from), "{from}");
        // Every occurrence: `OBJECT = IMAGE` is closed by `END_OBJECT = IMAGE`.
        let bad = ok.replace(from, to);
        let e = read_detached(&bad, &d, "BAD.LBL").expect_err(to);
        assert_eq!(
            (e.product.as_str(), e.field.as_str()),
            ("BAD.LBL", field),
            "{to}: {e}"
        );
    }
    // A label that does not parse names the label and its line.
    let e = read_detached("PDS_VERSION_ID = PDS3\nX = (1,\n", &d, "L").expect_err("odl");
    assert_eq!(e.field, "label");
    assert!(e.message.contains("line"), "{e}");
    // An attached label may not send the reader to another file.
    let mut a = ok.clone().into_bytes();
    a.extend_from_slice(&d);
    assert_eq!(
        read_attached(&a, "A.IMG").expect_err("other file").field,
        "^IMAGE"
    );
}

#[test]
fn png_and_tiff_grey_images_read_at_8_and_16_bits_and_colour_is_refused() {
    let px: Vec<f32> = pattern(33, 17).into_iter().map(f32::from).collect();
    let img16 = GreyImage::new(33, 17, px.clone(), 65535.0).expect("image");
    let img8 =
        GreyImage::new(33, 17, px.iter().map(|v| v % 256.0).collect(), 255.0).expect("image");
    for (img, depth) in [(&img16, Depth::Sixteen), (&img8, Depth::Eight)] {
        for bytes in [
            raster::write_png(img, depth).expect("png"),
            raster::write_tiff(img, depth).expect("tiff"),
        ] {
            let back = raster::read(&bytes, "lab.img").expect("reads");
            assert_eq!(&back, img);
        }
    }
    // An RGB PNG, written by the png crate directly.
    let mut rgb = Vec::new();
    {
        let mut e = png::Encoder::new(&mut rgb, 2, 2);
        e.set_color(png::ColorType::Rgb);
        e.set_depth(png::BitDepth::Eight);
        let mut w = e.write_header().expect("header");
        w.write_image_data(&[0; 12]).expect("data");
    }
    let e = raster::read(&rgb, "colour.png").expect_err("colour");
    assert_eq!(e.product, "colour.png");
    assert!(e.message.contains("grey"), "{e}");
}
