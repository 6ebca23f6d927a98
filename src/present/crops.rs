//! A detection's crop for people: the sensor's values stretched to 8 bits between the
//! crop's 1st and 99th percentiles, with the found pixel marked by a green cross and the
//! predicted one by a red ring, as an RGB PNG. A tag's four corners found are outlined in
//! green, its first corner in the layout's order (−s/2, −s/2) marked by a yellow square.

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
    let corners = &view.corners_px;
    for (k, a) in corners.iter().enumerate() {
        let b = corners[(k + 1) % corners.len()];
        // One dot per half pixel along the edge, at most 1,024 (the crop is at most 128 px
        // across, so a stored corner far outside it still costs a bounded loop); a length
        // that is not a number gives one step.
        let length = (b[0] - a[0]).hypot(b[1] - a[1]);
        let steps = if length.is_finite() {
            (length * 2.0).clamp(1.0, 1024.0) as usize
        } else {
            1
        };
        for i in 0..=steps {
            let t = i as f64 / steps as f64;
            let s = (a[0] + t * (b[0] - a[0])).round() as i64;
            let l = (a[1] + t * (b[1] - a[1])).round() as i64;
            put(&mut rgb, w, h, s, l, [0, 255, 0]);
        }
    }
    if let Some(first) = corners.first() {
        let (s, l) = (first[0].round() as i64, first[1].round() as i64);
        for ds in -1..=1 {
            for dl in -1..=1 {
                put(&mut rgb, w, h, s + ds, l + dl, [255, 255, 0]);
            }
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
