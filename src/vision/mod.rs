//! Fiducials found in the images: a grey image in memory ([`GreyImage`]), the search
//! window the arm's pose predicts ([`window`]), and the sub-pixel detectors of ring
//! fiducials ([`ring`]) and AprilTags ([`tag`], [`tag36h11`]) fitted through the camera
//! model. Pure: no I/O, no HTTP, no
//! storage; `formats` reads the image products into a [`GreyImage`].
//!
//! Pixel coordinates are the camera models' throughout: `(sample, line)`, with the first
//! pixel's *centre* at `(0, 0)`, so the image covers `[-0.5, width - 0.5]` by
//! `[-0.5, height - 0.5]`. The value stored at index `(s, l)` is the pixel whose centre is
//! `(s, l)`.

mod fit;
pub mod ring;
pub mod tag;
pub mod tag36h11;
pub mod window;

use thiserror::Error;

/// How good a detection is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quality {
    /// Fitted ring level minus background, DN (negative for a dark ring); for a tag, its
    /// white level minus its black.
    pub contrast_dn: f64,
    /// Michelson contrast of the ring against its surround, 0 to 1.
    pub michelson_contrast: f64,
    /// The background at the fit region's centre, DN.
    pub background_dn: f64,
    /// The image's noise in the window, DN (robust, from neighbouring pixels).
    pub noise_dn: f64,
    /// Root mean square of the fit's residual, DN.
    pub residual_rms_dn: f64,
    /// The residual as an edge displacement: `rms·√(2π)·σ/|contrast|`, pixels.
    pub fit_residual_px: f64,
    /// The edge's fitted width σ (blur and pixel footprint), pixels: the edge sharpness.
    pub edge_sigma_px: f64,
    /// Correlation of the fitted image with the pixels, −1 to 1.
    pub score: f64,
    /// Saturated pixels on the fiducial.
    pub saturated_pixels: usize,
    /// Their share of the fiducial's pixels.
    pub saturation_fraction: f64,
    /// Levenberg–Marquardt iterations.
    pub iterations: usize,
}

impl Quality {
    /// True when every figure is a finite number.
    pub fn is_finite(&self) -> bool {
        [
            self.contrast_dn,
            self.michelson_contrast,
            self.background_dn,
            self.noise_dn,
            self.residual_rms_dn,
            self.edge_sigma_px,
            self.score,
            self.saturation_fraction,
        ]
        .iter()
        .all(|v| v.is_finite())
    }
}

/// A fiducial found in one image, ring or tag.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// The fiducial origin's pixel `(sample, line)`: the ring's or the tag's centre.
    pub pixel: nalgebra::Vector2<f64>,
    /// σ along the worst axis (of the worst corner, for a tag), pixels.
    pub pixel_sigma_px: f64,
    /// A tag's corners in its layout's order; empty for a ring.
    pub corners: Vec<nalgebra::Vector2<f64>>,
    /// What a tag's cells read as.
    pub reading: Option<tag36h11::Reading>,
    /// Quality figures.
    pub quality: Quality,
}

impl From<ring::RingDetection> for Detection {
    fn from(d: ring::RingDetection) -> Detection {
        Detection {
            pixel: d.pixel,
            pixel_sigma_px: d.pixel_sigma_px,
            corners: Vec::new(),
            reading: None,
            quality: d.quality,
        }
    }
}

impl From<tag::TagDetection> for Detection {
    fn from(d: tag::TagDetection) -> Detection {
        Detection {
            pixel: d.pixel,
            pixel_sigma_px: d.pixel_sigma_px,
            corners: d.corners.to_vec(),
            reading: Some(d.reading),
            quality: d.quality,
        }
    }
}

/// Why a fiducial was not found.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DetectError {
    /// Nothing in the window passes as the fiducial.
    #[error("not found in the window: {0}")]
    NotFound(String),
    /// The camera model failed on a pixel of the window.
    #[error("camera model: {0}")]
    Camera(#[from] crate::geometry::camera::CameraError),
}

/// Largest side of an image read, pixels. MER's cameras are 1024 × 1024; 8,192 admits
/// any lab camera, and bounds the memory one image can take (256 MiB of `f32`).
pub const MAX_SIDE_PX: usize = 8192;

/// A grey image of `width × height` samples, row-major, in data numbers (DN).
#[derive(Debug, Clone, PartialEq)]
pub struct GreyImage {
    width: usize,
    height: usize,
    pixels: Vec<f32>,
    full_scale_dn: f32,
}

/// An image that could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ImageError {
    /// The size is zero, too large, or disagrees with the pixels given.
    #[error("image of {width} × {height} pixels with {given} values: {why}")]
    Size {
        /// Samples per line.
        width: usize,
        /// Lines.
        height: usize,
        /// Values given.
        given: usize,
        /// What is wrong.
        why: &'static str,
    },
    /// The full-scale value is not positive and finite.
    #[error("full-scale value must be positive and finite, got {0}")]
    FullScale(f32),
    /// A pixel value is NaN or infinite.
    #[error("pixel {index} is not finite")]
    NonFinite {
        /// Row-major index.
        index: usize,
    },
}

impl GreyImage {
    /// An image from row-major values. `full_scale_dn` is the value a saturated pixel
    /// reads (4095 for MER's 12-bit cameras, 255 for an 8-bit image).
    ///
    /// # Errors
    /// [`ImageError`] for a zero or too large size, a value count other than
    /// `width × height`, a full scale that is not positive and finite, or a value that is
    /// not finite.
    pub fn new(
        width: usize,
        height: usize,
        pixels: Vec<f32>,
        full_scale_dn: f32,
    ) -> Result<GreyImage, ImageError> {
        let size = |why| ImageError::Size {
            width,
            height,
            given: pixels.len(),
            why,
        };
        if width == 0 || height == 0 {
            return Err(size("a side is zero"));
        }
        if width > MAX_SIDE_PX || height > MAX_SIDE_PX {
            return Err(size("a side is above 8192 pixels"));
        }
        if pixels.len() != width * height {
            return Err(size("the value count is not width × height"));
        }
        if !(full_scale_dn.is_finite() && full_scale_dn > 0.0) {
            return Err(ImageError::FullScale(full_scale_dn));
        }
        if let Some(index) = pixels.iter().position(|p| !p.is_finite()) {
            return Err(ImageError::NonFinite { index });
        }
        Ok(GreyImage {
            width,
            height,
            pixels,
            full_scale_dn,
        })
    }

    /// Samples per line.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Lines.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The value a saturated pixel reads, DN.
    pub fn full_scale_dn(&self) -> f32 {
        self.full_scale_dn
    }

    /// The row-major values.
    pub fn pixels(&self) -> &[f32] {
        &self.pixels
    }

    /// The pixel whose centre is `(sample, line)`, or `None` off the image.
    pub fn get(&self, sample: i64, line: i64) -> Option<f32> {
        let (s, l) = (usize::try_from(sample).ok()?, usize::try_from(line).ok()?);
        (s < self.width && l < self.height).then(|| self.pixels[l * self.width + s])
    }

    /// True when the pixel at `(sample, line)` reads full scale (or more).
    pub fn is_saturated(&self, sample: i64, line: i64) -> bool {
        self.get(sample, line)
            .is_some_and(|v| v >= self.full_scale_dn)
    }

    /// A copy of the rectangle `[s0, s0 + w) × [l0, l0 + h)`, clipped to the image, with
    /// the offset of its first pixel; `None` when nothing of it is on the image.
    pub fn crop(&self, s0: i64, l0: i64, w: usize, h: usize) -> Option<(GreyImage, [i64; 2])> {
        let cs0 = s0.max(0);
        let cl0 = l0.max(0);
        let cs1 = (s0 + w as i64).min(self.width as i64);
        let cl1 = (l0 + h as i64).min(self.height as i64);
        if cs1 <= cs0 || cl1 <= cl0 {
            return None;
        }
        let (cw, ch) = ((cs1 - cs0) as usize, (cl1 - cl0) as usize);
        let mut out = Vec::with_capacity(cw * ch);
        for l in cl0..cl1 {
            let row = l as usize * self.width;
            out.extend_from_slice(&self.pixels[row + cs0 as usize..row + cs1 as usize]);
        }
        Some((
            GreyImage {
                width: cw,
                height: ch,
                pixels: out,
                full_scale_dn: self.full_scale_dn,
            },
            [cs0, cl0],
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_values_and_full_scale_are_checked() {
        assert!(GreyImage::new(2, 2, vec![0.0; 4], 255.0).is_ok());
        assert!(GreyImage::new(2, 2, vec![0.0; 3], 255.0).is_err());
        assert!(GreyImage::new(0, 2, vec![], 255.0).is_err());
        assert!(GreyImage::new(MAX_SIDE_PX + 1, 1, vec![0.0; MAX_SIDE_PX + 1], 255.0).is_err());
        assert!(GreyImage::new(1, 1, vec![f32::NAN], 255.0).is_err());
        assert!(GreyImage::new(1, 1, vec![0.0], 0.0).is_err());
    }

    #[test]
    fn index_s_l_is_the_pixel_centred_at_s_l_and_a_crop_keeps_its_offset() {
        let img =
            GreyImage::new(3, 2, vec![0.0, 1.0, 2.0, 10.0, 11.0, 12.0], 255.0).expect("image");
        assert_eq!(img.get(2, 1), Some(12.0));
        assert_eq!(img.get(3, 0), None);
        assert_eq!(img.get(-1, 0), None);
        let (c, at) = img.crop(1, -5, 5, 6).expect("crop");
        assert_eq!((c.width(), c.height(), at), (2, 1, [1, 0]));
        assert_eq!(c.pixels(), &[1.0, 2.0]);
        assert!(img.crop(3, 0, 2, 2).is_none());
    }
}
