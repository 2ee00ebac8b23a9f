mod analysis_support;
use analysis_support::*;
use elumination::analysis::*;
#[test]
fn probe() {
    let jpeg = jpeg_bytes(&realistic(640, 480, 45.0, 60.0, 1), 90);
    for frac in [0.3, 0.5, 0.9, 0.99] {
        let cut = (jpeg.len() as f64 * frac) as usize;
        println!(
            "{frac}: {:?}",
            decode_bytes(&jpeg[..cut], &DecodeLimits::default()).map(|d| d.width)
        );
    }
    let png = {
        let mut c = std::io::Cursor::new(Vec::new());
        image::DynamicImage::ImageRgb8(realistic(640, 480, 45.0, 60.0, 1))
            .write_to(&mut c, image::ImageFormat::WebP)
            .unwrap();
        c.into_inner()
    };
    for frac in [0.3, 0.5, 0.9, 0.99] {
        let cut = (png.len() as f64 * frac) as usize;
        println!(
            "webp {frac}: {:?}",
            decode_bytes(&png[..cut], &DecodeLimits::default()).map(|d| d.width)
        );
    }
}
