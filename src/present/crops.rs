//! A detection's crop for people: the sensor's values stretched to 8 bits between the
//! crop's 1st and 99th percentiles, with the found pixel marked by a green cross and the
//! predicted one by a red ring, as an RGB PNG.

use crate::service::images::CropView;

fn put(rgb: &mut [u8], w: usize, h: usize, s: i64, l: i64, colour: [u8; 3]) {
    if s >= 0 && l >= 0 && (s as usize) < w && (l as usize) < h {
        let k = 3 * (l as usize * w + s as usize);
        rgb[k..k + 3].copy_from_slice(&colour);
    }
}

/// The crop as an RGB PNG with its marks.
///
/// # Errors
/// The encoder's message.
pub fn marked_png(view: &CropView) -> Result<Vec<u8>, String> {
    let img = &view.image;
    let (w, h) = (img.width(), img.height());
    let mut sorted: Vec<f32> = img.pixels().to_vec();
    sorted.sort_by(f32::total_cmp);
    let lo = sorted[sorted.len() / 100];
    let hi = sorted[(sorted.len() * 99 / 100).min(sorted.len() - 1)];
    let span = (hi - lo).max(1.0);
    let mut rgb: Vec<u8> = img
        .pixels()
        .iter()
        .flat_map(|&v| {
            let g = (((v - lo) / span).clamp(0.0, 1.0) * 255.0).round() as u8;
            [g, g, g]
        })
        .collect();
    let (fs, fl) = (
        view.found_px[0].round() as i64,
        view.found_px[1].round() as i64,
    );
    for d in -4i64..=4 {
        if d.abs() > 1 {
            put(&mut rgb, w, h, fs + d, fl, [0, 255, 0]);
            put(&mut rgb, w, h, fs, fl + d, [0, 255, 0]);
        }
    }
    for k in 0..48 {
        let a = f64::from(k) * std::f64::consts::TAU / 48.0;
        let s = (view.predicted_px[0] + 6.0 * a.cos()).round() as i64;
        let l = (view.predicted_px[1] + 6.0 * a.sin()).round() as i64;
        put(&mut rgb, w, h, s, l, [255, 0, 0]);
    }
    let mut out = Vec::new();
    let mut e = png::Encoder::new(&mut out, w as u32, h as u32);
    e.set_color(png::ColorType::Rgb);
    e.set_depth(png::BitDepth::Eight);
    let mut writer = e.write_header().map_err(|e| e.to_string())?;
    writer.write_image_data(&rgb).map_err(|e| e.to_string())?;
    writer.finish().map_err(|e| e.to_string())?;
    Ok(out)
}
