//! The framebuffer and its outputs.
//!
//! * [`Frame`] holds linear RGB per pixel in the renderer's units: **luminance-like
//!   radiance in cd/m² (nits) per channel**, glTF intensities taken as photometric
//!   (candela, lux) and colours as linear RGB weights. A white Lambert surface of albedo
//!   ρ under E lux shows ρ E / π.
//! * PNG: `sRGB_OETF(curve(value × 2^EV / 683))` per channel, 8 bits. At EV 0 the scale
//!   1/683 (lm/W) is the one Blender's glTF importer applies to lights (W = cd × 4π / 683,
//!   sun W/m² = lux / 683), so EV 0 here is Blender's exposure 0: 500 lux on an 80 %
//!   albedo diffuse surface is 0.8 × 500 / π / 683 = 0.186, scene-linear middle grey.
//!   The default curve is [`ToneCurve::Aces`], which maps 0.18 to 0.267 before encoding.
//! * OpenEXR: the framebuffer as is (32-bit float RGB, cd/m²), not exposed, not
//!   tone-mapped. Blender's EXR of the same glTF is this divided by 683.

use super::RenderError;
use crate::common::colour::srgb_oetf;
use std::path::Path;

/// Luminous efficacy used to turn photometric values into Blender's radiometric scene
/// values (lm/W, as Blender's glTF importer and the glTF specification; `crate::common::units`).
pub const LUMENS_PER_WATT: f32 = crate::common::units::LUMENS_PER_WATT as f32;

/// Scene-linear middle grey.
pub const MIDDLE_GREY: f32 = 0.18;

/// The curve applied to exposed scene-linear values before sRGB encoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ToneCurve {
    /// Krzysztof Narkowicz's 2015 fit of the ACES filmic curve,
    /// `x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14)`, clamped to [0, 1], per channel.
    /// Highlights roll off instead of clipping; 0.18 becomes 0.267 (sRGB 0.55).
    #[default]
    Aces,
    /// None: clip to [0, 1] (Blender's "Standard" view transform). 0.18 stays 0.18
    /// (sRGB 0.46).
    Clip,
}

impl ToneCurve {
    /// The curve at scene-linear `x` (negative values taken as 0): a display-linear value
    /// in [0, 1].
    pub fn apply(self, x: f32) -> f32 {
        let x = x.max(0.0);
        match self {
            ToneCurve::Aces => {
                ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0)
            }
            ToneCurve::Clip => x.min(1.0),
        }
    }
}

/// Exposure and tone curve for 8-bit output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToneMapping {
    /// Stops: the framebuffer is multiplied by `2^exposure_ev / 683`.
    pub exposure_ev: f32,
    /// The curve applied after the exposure, before the sRGB encoding.
    pub curve: ToneCurve,
}

impl Default for ToneMapping {
    fn default() -> Self {
        ToneMapping {
            exposure_ev: 0.0,
            curve: ToneCurve::Aces,
        }
    }
}

impl ToneMapping {
    /// The factor from framebuffer values (cd/m²) to exposed scene-linear values.
    pub fn scale(&self) -> f32 {
        self.exposure_ev.exp2() / LUMENS_PER_WATT
    }

    /// One channel, framebuffer value to display-encoded [0, 1].
    pub fn encode(&self, value: f32) -> f32 {
        srgb_oetf(self.curve.apply(value * self.scale()))
    }
}

/// A rendered picture: linear RGB in cd/m², rows from the top.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub(crate) width: u32,
    pub(crate) height: u32,
    pub(crate) pixels: Vec<[f32; 3]>,
    /// What the scene's reading skipped (degenerate triangles, ...), one sentence each.
    pub(crate) warnings: Vec<String>,
}

impl Frame {
    /// Remarks on the scene rendered (skipped degenerate triangles, ...).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Picture width, pixels.
    pub fn width(&self) -> u32 {
        self.width
    }
    /// Picture height, pixels.
    pub fn height(&self) -> u32 {
        self.height
    }
    /// All pixels, row by row from the top-left.
    pub fn pixels(&self) -> &[[f32; 3]] {
        &self.pixels
    }
    /// Pixel (x, y); (0, 0) is the top-left. Out of range: `None`.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[f32; 3]> {
        (x < self.width && y < self.height)
            .then(|| self.pixels[(y as usize) * self.width as usize + x as usize])
    }

    /// Rec. 709 luminance of a pixel value.
    pub fn luminance_of(p: [f32; 3]) -> f32 {
        0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]
    }

    /// Mean Rec. 709 luminance over all pixels, cd/m².
    pub fn mean_luminance(&self) -> f32 {
        let n = self.pixels.len().max(1) as f64;
        (self
            .pixels
            .iter()
            .map(|&p| f64::from(Self::luminance_of(p)))
            .sum::<f64>()
            / n) as f32
    }

    /// The exposure (stops) that puts the frame's log-average luminance at middle grey
    /// (0.18 scene-linear); 0 for a black frame. A helper for a scene whose light levels
    /// are unknown; the default exposure is 0.
    pub fn middle_grey_ev(&self) -> f32 {
        let lit: Vec<f64> = self
            .pixels
            .iter()
            .map(|&p| f64::from(Self::luminance_of(p)))
            .filter(|&y| y > 0.0)
            .collect();
        if lit.is_empty() {
            return 0.0;
        }
        let log_avg = (lit.iter().map(|y| y.ln()).sum::<f64>() / lit.len() as f64).exp();
        (f64::from(MIDDLE_GREY) * f64::from(LUMENS_PER_WATT) / log_avg).log2() as f32
    }

    /// The tone-mapped, sRGB-encoded 8-bit picture.
    pub fn to_rgb8(&self, tone: &ToneMapping) -> image::RgbImage {
        let mut bytes = Vec::with_capacity(self.pixels.len() * 3);
        for p in &self.pixels {
            for &c in p {
                bytes.push((tone.encode(c) * 255.0 + 0.5).clamp(0.0, 255.0) as u8);
            }
        }
        image::RgbImage::from_raw(self.width, self.height, bytes)
            .unwrap_or_else(|| image::RgbImage::new(self.width, self.height))
    }

    /// PNG bytes of [`Frame::to_rgb8`].
    pub fn to_png_bytes(&self, tone: &ToneMapping) -> Result<Vec<u8>, RenderError> {
        let mut out = std::io::Cursor::new(Vec::new());
        self.to_rgb8(tone)
            .write_to(&mut out, image::ImageFormat::Png)
            .map_err(|e| RenderError::Encode(e.to_string()))?;
        Ok(out.into_inner())
    }

    /// Write a PNG file.
    pub fn to_png(&self, path: &Path, tone: &ToneMapping) -> Result<(), RenderError> {
        let bytes = self.to_png_bytes(tone)?;
        std::fs::write(path, bytes).map_err(|e| RenderError::Write(write_cause(&e)))
    }

    /// OpenEXR bytes: the framebuffer as 32-bit float RGB, cd/m².
    pub fn to_exr_bytes(&self) -> Result<Vec<u8>, RenderError> {
        let data: Vec<f32> = self.pixels.iter().flatten().copied().collect();
        let img = image::Rgb32FImage::from_raw(self.width, self.height, data)
            .ok_or_else(|| RenderError::Encode("framebuffer size mismatch".into()))?;
        let mut out = std::io::Cursor::new(Vec::new());
        img.write_to(&mut out, image::ImageFormat::OpenExr)
            .map_err(|e| RenderError::Encode(e.to_string()))?;
        Ok(out.into_inner())
    }

    /// Write an OpenEXR file (linear, un-tonemapped, cd/m²).
    pub fn to_exr(&self, path: &Path) -> Result<(), RenderError> {
        let bytes = self.to_exr_bytes()?;
        std::fs::write(path, bytes).map_err(|e| RenderError::Write(write_cause(&e)))
    }
}

fn write_cause(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such directory".to_string(),
        std::io::ErrorKind::PermissionDenied => "permission denied".to_string(),
        _ => {
            let s = e.to_string();
            match s.find(" (os error") {
                Some(i) => s[..i].to_string(),
                None => s,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(pixels: Vec<[f32; 3]>, w: u32, h: u32) -> Frame {
        Frame {
            warnings: Vec::new(),
            width: w,
            height: h,
            pixels,
        }
    }

    #[test]
    fn default_exposure_puts_500_lux_on_80_percent_albedo_at_middle_grey() {
        let radiance = 0.8 * 500.0 / std::f32::consts::PI;
        let linear = radiance * ToneMapping::default().scale();
        assert!((linear - 0.186).abs() < 0.001, "{linear}");
        // One stop more doubles it.
        let up = ToneMapping {
            exposure_ev: 1.0,
            ..Default::default()
        };
        assert!((radiance * up.scale() - 2.0 * linear).abs() < 1e-6);
    }

    #[test]
    fn tone_curves() {
        assert_eq!(ToneCurve::Clip.apply(0.18), 0.18);
        assert_eq!(ToneCurve::Clip.apply(3.0), 1.0);
        let a = ToneCurve::Aces.apply(0.18);
        assert!((a - 0.2669).abs() < 1e-3, "{a}");
        assert!(ToneCurve::Aces.apply(100.0) <= 1.0);
        assert_eq!(ToneCurve::Aces.apply(0.0), 0.0);
        // Monotonic.
        let mut last = 0.0;
        for i in 1..200 {
            let v = ToneCurve::Aces.apply(i as f32 * 0.05);
            assert!(v >= last);
            last = v;
        }
        assert!((srgb_oetf(0.18) - 0.4614).abs() < 1e-3);
        assert!((srgb_oetf(1.0) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn png_and_exr_round_trip_through_image() {
        let (w, h) = (5u32, 3u32);
        let pixels: Vec<[f32; 3]> = (0..w * h)
            .map(|i| [i as f32 * 10.0, 100.0, 1000.0 - i as f32])
            .collect();
        let f = frame(pixels.clone(), w, h);
        let tone = ToneMapping {
            exposure_ev: 2.0,
            curve: ToneCurve::Clip,
        };
        let png = f.to_png_bytes(&tone).unwrap();
        let back = image::load_from_memory(&png).unwrap().to_rgb8();
        assert_eq!(back.dimensions(), (w, h));
        for (p, src) in back.pixels().zip(&pixels) {
            let expect = src.map(|c| (tone.encode(c) * 255.0 + 0.5) as u8);
            assert_eq!(p.0, expect);
        }
        let exr = f.to_exr_bytes().unwrap();
        let back = image::load_from_memory(&exr).unwrap().to_rgb32f();
        assert_eq!(back.dimensions(), (w, h));
        for (i, p) in back.pixels().enumerate() {
            assert_eq!(p.0, pixels[i]);
        }
    }

    #[test]
    fn middle_grey_exposure() {
        let f = frame(vec![[127.32; 3]; 4], 2, 2);
        let ev = f.middle_grey_ev();
        let t = ToneMapping {
            exposure_ev: ev,
            ..Default::default()
        };
        assert!((127.32 * t.scale() - 0.18).abs() < 1e-4);
        assert_eq!(frame(vec![[0.0; 3]; 4], 2, 2).middle_grey_ev(), 0.0);
    }

    #[test]
    fn unwritable_output_is_a_typed_error() {
        let f = frame(vec![[1.0; 3]], 1, 1);
        let err = f
            .to_png(Path::new("/nonexistent-dir/x.png"), &ToneMapping::default())
            .unwrap_err();
        assert!(matches!(err, RenderError::Write(_)), "{err}");
    }
}
