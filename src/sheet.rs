//! The contact sheet of a render (`elum render --sheet`, `docs/render.md`, "The contact
//! sheet"): the reference, the render and the stencil preview side by side, over a panel
//! that gives the analysis (θ as an arrow on a dial, β, the entropy, the setup and the
//! key/fill ratio, the five hue swatches) and the rig's key/fill ratio at the target.
//! Drawn with `imageproc` and DejaVu Sans ([`crate::common::fonts::Fonts`]).
//!
//! Layout ([`layout`]): every tile is [`tile_height`] pixels high (the render's height, at
//! most [`MAX_TILE_HEIGHT`]); each image is resized to that height with its aspect kept
//! (`image::imageops::resize`, Triangle filter; an image already that high is copied
//! as is), by [`tile`]. Tiles sit in a row `MARGIN` from the edges, `GAP` apart, under a
//! `LABEL` strip; the panel of `PANEL` pixels is below them. Swatches are HSV(hue, 1, 1)
//! ([`hue_colour`]).

use crate::common::fonts::Fonts;
use crate::protocol::{Analysis, Setup};
use crate::rig::{Rig, Role};
use image::{Rgb, RgbImage};
use imageproc::drawing::{
    draw_filled_rect_mut, draw_hollow_circle_mut, draw_line_segment_mut, draw_polygon_mut,
    draw_text_mut,
};
use imageproc::point::Point;
use imageproc::rect::Rect;

/// The tallest tile, in pixels.
pub const MAX_TILE_HEIGHT: u32 = 360;
/// Space around the sheet's content.
pub const MARGIN: u32 = 16;
/// Space between tiles.
pub const GAP: u32 = 16;
/// The strip above the tiles that names them.
pub const LABEL: u32 = 26;
/// The annotation panel's height.
pub const PANEL: u32 = 190;
/// The narrowest sheet (the panel's text needs it).
pub const MIN_WIDTH: u32 = 900;
/// Radius of θ's dial.
pub const DIAL_RADIUS: u32 = 64;
/// Side of a hue swatch.
pub const SWATCH: u32 = 40;

/// The sheet's background.
pub const BACKGROUND: [u8; 3] = [24, 24, 28];
/// The colour of θ's arrow.
pub const ARROW: [u8; 3] = [255, 176, 0];
/// How far from the dial's centre θ's arrow ends (its head's tip), pixels: the light
/// arrives at the subject.
pub const ARROW_TIP: f32 = 6.0;
/// The length of θ's arrowhead, pixels.
pub const ARROW_HEAD: f32 = 16.0;
const TEXT: [u8; 3] = [235, 235, 235];
const DIM: [u8; 3] = [150, 150, 160];
/// The outline of the subject the light was read on.
const SUBJECT: [u8; 3] = [255, 200, 40];

/// What a sheet shows. Images are 8-bit sRGB.
#[derive(Debug, Clone, Copy)]
pub struct SheetInput<'a> {
    /// The reference still (`None` when the lighting did not come from an image).
    pub reference: Option<&'a RgbImage>,
    /// The render of the rigged scene.
    pub render: &'a RgbImage,
    /// The analyser's stencil preview of the reference.
    pub stencil: Option<&'a RgbImage>,
    /// The reference's analysis (a light document's first, or the still's).
    pub analysis: Option<&'a Analysis>,
    /// The rig that lit the render.
    pub rig: Option<&'a Rig>,
    /// A line said under the title, e.g. why there is no reference image.
    pub note: Option<&'a str>,
    /// The title line (the reference's name and the scene's).
    pub title: &'a str,
}

/// Errors of the sheet.
#[derive(Debug, thiserror::Error)]
pub enum SheetError {
    /// No DejaVu Sans (`fonts-dejavu-core`).
    #[error("{0}")]
    Font(String),
    /// The render has no pixels (a 0-pixel width or height).
    #[error("the render has no pixels")]
    Empty,
}

/// Where things are on a sheet.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// The sheet's width, pixels.
    pub width: u32,
    /// The sheet's height, pixels.
    pub height: u32,
    /// Tile rectangles `(x, y, w, h)`: reference, render, stencil (absent ones `None`).
    pub reference: Option<(u32, u32, u32, u32)>,
    /// The render's tile rectangle `(x, y, w, h)`, pixels.
    pub render: (u32, u32, u32, u32),
    /// The stencil preview's tile rectangle `(x, y, w, h)`, pixels; `None` without a
    /// stencil.
    pub stencil: Option<(u32, u32, u32, u32)>,
    /// Centre of θ's dial.
    pub dial: (u32, u32),
    /// Top-left corners of the hue swatches, in the analysis's order.
    pub swatches: Vec<(u32, u32)>,
    /// Left edge of the panel's text.
    pub text_x: u32,
    /// Top edge of the panel under the tiles, pixels.
    pub panel_y: u32,
}

/// The tiles' height for a render `render_height` pixels high.
pub fn tile_height(render_height: u32) -> u32 {
    render_height.clamp(1, MAX_TILE_HEIGHT)
}

fn tile_width(image: &RgbImage, height: u32) -> u32 {
    let w = f64::from(image.width()) * f64::from(height) / f64::from(image.height().max(1));
    (w.round() as u32).max(1)
}

/// An image resized to `height` pixels, its aspect kept (Triangle filter), as on the sheet.
pub fn tile(image: &RgbImage, height: u32) -> RgbImage {
    if image.height() == height {
        return image.clone();
    }
    let w = tile_width(image, height);
    image::imageops::resize(image, w, height, image::imageops::FilterType::Triangle)
}

/// The sRGB colour of a swatch: HSV(`degrees`, 1, 1).
pub fn hue_colour(degrees: f64) -> [u8; 3] {
    let h = degrees.rem_euclid(360.0) / 60.0;
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    let (r, g, b) = match h as u32 {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    [r, g, b].map(|c: f64| (c * 255.0).round() as u8)
}

/// The layout of a sheet for `input`.
pub fn layout(input: &SheetInput) -> Layout {
    let h = tile_height(input.render.height());
    let top = MARGIN + 2 * LABEL;
    let mut x = MARGIN;
    let mut place = |img: &RgbImage| {
        let w = tile_width(img, h);
        let r = (x, top + LABEL, w, h);
        x += w + GAP;
        r
    };
    let reference = input.reference.map(&mut place);
    let render = place(input.render);
    let stencil = input.stencil.map(&mut place);
    let width = (x - GAP + MARGIN).max(MIN_WIDTH);
    let panel_y = top + LABEL + h + GAP;
    let height = panel_y + PANEL + MARGIN;
    let dial = (MARGIN + DIAL_RADIUS + 8, panel_y + PANEL / 2);
    let text_x = dial.0 + DIAL_RADIUS + 32;
    let swatch_x = text_x + 400;
    let swatches = input
        .analysis
        .map(|a| {
            (0..a.colour.hues.len().min(5) as u32)
                .map(|i| (swatch_x + i * (SWATCH + 12), panel_y + 40))
                .collect()
        })
        .unwrap_or_default();
    Layout {
        width,
        height,
        reference,
        render,
        stencil,
        dial,
        swatches,
        text_x,
        panel_y,
    }
}

/// The rig's key/fill ratio at the target: the key's illuminance over the fill's.
pub fn rig_key_fill(rig: &Rig) -> Option<f64> {
    let lux = |role| {
        rig.lights
            .iter()
            .find(|l| l.role == role)
            .map(|l| l.illuminance)
    };
    match (lux(Role::Key), lux(Role::Fill)) {
        (Some(k), Some(f)) if f > 0.0 => Some(k / f),
        _ => None,
    }
}

/// θ with its confidence; below the analyser's cut-off "no dominant light", below
/// [`crate::analysis::WEAK_CONFIDENCE`] "uncertain: weak".
fn theta_line(d: &crate::protocol::Direction) -> String {
    let mark = if !d.dominant {
        ", no dominant light"
    } else if d.confidence < crate::analysis::WEAK_CONFIDENCE {
        ", uncertain: weak"
    } else {
        ""
    };
    format!("θ {:.1}°{mark} (confidence {:.2})", d.theta, d.confidence)
}

fn setup_text(setup: Setup) -> String {
    match setup {
        Setup::ThreePoint { key_fill_ratio } => {
            format!("three-point, key/fill {key_fill_ratio:.2}:1")
        }
        Setup::CrossKeys => "cross keys (no fill)".into(),
    }
}

/// Draw the sheet.
pub fn draw(input: &SheetInput, fonts: &Fonts) -> Result<RgbImage, SheetError> {
    if input.render.width() == 0 || input.render.height() == 0 {
        return Err(SheetError::Empty);
    }
    let l = layout(input);
    let mut img = RgbImage::from_pixel(l.width, l.height, Rgb(BACKGROUND));
    let h = tile_height(input.render.height());
    let scale = |s: f32| ab_glyph::PxScale::from(s);
    let text = |img: &mut RgbImage, x: u32, y: u32, size: f32, colour, s: &str| {
        draw_text_mut(
            img,
            Rgb(colour),
            x as i32,
            y as i32,
            scale(size),
            fonts.regular(),
            s,
        );
    };
    draw_text_mut(
        &mut img,
        Rgb(TEXT),
        MARGIN as i32,
        MARGIN as i32,
        scale(20.0),
        fonts.bold(),
        input.title,
    );
    if let Some(note) = input.note {
        text(&mut img, MARGIN, MARGIN + LABEL, 16.0, DIM, note);
    }
    let tiles = [
        (l.reference, input.reference, "reference"),
        (Some(l.render), Some(input.render), "render"),
        (l.stencil, input.stencil, "stencil preview"),
    ];
    for (rect, image, name) in tiles {
        if let (Some((x, y, _, _)), Some(image)) = (rect, image) {
            image::imageops::replace(&mut img, &tile(image, h), i64::from(x), i64::from(y));
            text(&mut img, x, y - LABEL + 4, 17.0, TEXT, name);
        }
    }
    // The subject the light was read on, outlined on the reference (its box is in the
    // reference's pixels; the tile is the reference scaled to the tile's height).
    if let (Some((x, y, w, th)), Some(reference), Some(light)) = (
        l.reference,
        input.reference,
        input.analysis.and_then(|a| a.light.as_ref()),
    ) {
        let s = f64::from(th) / f64::from(reference.height().max(1));
        let b = &light.subject;
        let bx = (b.x * s).round().max(0.0) as u32;
        let by = (b.y * s).round().max(0.0) as u32;
        let bw = ((b.w * s).round() as u32).clamp(1, w.saturating_sub(bx).max(1));
        let bh = ((b.h * s).round() as u32).clamp(1, th.saturating_sub(by).max(1));
        for inset in 0..2u32 {
            if bw > 2 * inset && bh > 2 * inset {
                imageproc::drawing::draw_hollow_rect_mut(
                    &mut img,
                    Rect::at((x + bx + inset) as i32, (y + by + inset) as i32)
                        .of_size(bw - 2 * inset, bh - 2 * inset),
                    Rgb(SUBJECT),
                );
            }
        }
    }

    // The panel.
    let (cx, cy) = (l.dial.0 as i32, l.dial.1 as i32);
    let r = DIAL_RADIUS as f32;
    let mut lines: Vec<String> = Vec::new();
    match input.analysis {
        Some(a) => {
            draw_hollow_circle_mut(&mut img, (cx, cy), DIAL_RADIUS as i32, Rgb(DIM));
            draw_line_segment_mut(
                &mut img,
                (cx as f32 - r, cy as f32),
                (cx as f32 + r, cy as f32),
                Rgb(DIM),
            );
            draw_line_segment_mut(
                &mut img,
                (cx as f32, cy as f32 - r),
                (cx as f32, cy as f32 + r),
                Rgb(DIM),
            );
            if a.direction.dominant {
                arrow(&mut img, (cx as f32, cy as f32), r - 4.0, a.direction.theta);
            }
            text(
                &mut img,
                l.dial.0 - DIAL_RADIUS,
                l.dial.1 + DIAL_RADIUS + 4,
                14.0,
                DIM,
                "θ: light from the tail",
            );
            lines.push(theta_line(&a.direction));
            lines.push(format!(
                "β {:+.2} (0 frontal, +1 from θ's side)",
                a.direction.beta
            ));
            lines.push(format!("entropy {:.3}", a.entropy));
            lines.push(format!("setup: {}", setup_text(a.setup)));
            let sx = l.swatches.first().map_or(0, |s| s.0);
            text(&mut img, sx, l.panel_y + 12, 16.0, TEXT, "hues");
            for (&(x, y), hue) in l.swatches.iter().zip(&a.colour.hues) {
                draw_filled_rect_mut(
                    &mut img,
                    Rect::at(x as i32, y as i32).of_size(SWATCH, SWATCH),
                    Rgb(hue_colour(hue.degrees)),
                );
                text(
                    &mut img,
                    x,
                    y + SWATCH + 4,
                    13.0,
                    DIM,
                    &format!("{:.0}°", hue.degrees),
                );
                text(
                    &mut img,
                    x,
                    y + SWATCH + 20,
                    13.0,
                    DIM,
                    &format!("{:.0}%", hue.weight * 100.0),
                );
            }
            if a.colour.hues.is_empty() {
                text(
                    &mut img,
                    sx.max(l.text_x + 400),
                    l.panel_y + 40,
                    14.0,
                    DIM,
                    "none",
                );
            }
        }
        None => lines.push("no analysis of a reference".into()),
    }
    if let Some(light) = input.analysis.and_then(|a| a.light.as_ref()) {
        lines.push(format!(
            "on the subject: θ {:.0}°, {:.0}° off axis, ratio {:.1}, {:.0} K",
            light.theta(),
            light.off_axis(),
            light.key_fill_ratio,
            light.kelvin
        ));
    }
    if let Some(rig) = input.rig {
        let ratio = rig_key_fill(rig).map_or_else(
            || "no fill".to_string(),
            |k| format!("key/fill {k:.2}:1 at the target"),
        );
        let disks = rig.lights.iter().filter(|l| l.size > 0.0).count();
        let sized = if disks > 0 {
            format!(", {disks} disks")
        } else {
            String::new()
        };
        lines.push(format!(
            "rig: {} lights{sized}, {}",
            rig.lights.len(),
            ratio
        ));
        if let Some(f) = &rig.fit {
            let mut parts = Vec::new();
            if let Some(d) = f.direction {
                parts.push(format!("Δθ {d:.0}°"));
            }
            if let Some(r) = f.ratio {
                parts.push(format!("ratio ×{r:.2}"));
            }
            if let Some(e) = f.ev {
                parts.push(format!("{e:+.2} EV"));
            }
            if let Some(c) = f.colour {
                parts.push(format!("colour {c:.1}°"));
            }
            if let Some(h) = f.hardness {
                parts.push(format!("hardness {h:+.2}"));
            }
            lines.push(format!("fit, render vs reference: {}", parts.join(", ")));
        }
    }
    for (i, line) in lines.iter().enumerate() {
        text(
            &mut img,
            l.text_x,
            l.panel_y + 16 + 24 * i as u32,
            18.0,
            TEXT,
            line,
        );
    }
    Ok(img)
}

/// θ's arrow on the dial, the way the light travels (the studio's dial draws the same):
/// its tail on the rim at `theta` degrees counter-clockwise from the image's right (y up),
/// `length` from `centre`, its head's tip [`ARROW_TIP`] from the centre. A shaft 5 pixels
/// wide and a head [`ARROW_HEAD`] long.
fn arrow(img: &mut RgbImage, centre: (f32, f32), length: f32, theta: f64) {
    let (s, c) = (theta.to_radians() as f32).sin_cos();
    let (dx, dy) = (c, -s); // image y points down
    let (nx, ny) = (-dy, dx);
    let at = |d: f32| (centre.0 + dx * d, centre.1 + dy * d);
    let tail = at(length);
    let tip = at(ARROW_TIP);
    let base = at(ARROW_TIP + ARROW_HEAD);
    let p = |x: f32, y: f32| Point::new(x.round() as i32, y.round() as i32);
    let half = 2.5;
    let shaft = [
        p(tail.0 + nx * half, tail.1 + ny * half),
        p(base.0 + nx * half, base.1 + ny * half),
        p(base.0 - nx * half, base.1 - ny * half),
        p(tail.0 - nx * half, tail.1 - ny * half),
    ];
    draw_polygon_mut(img, &shaft, Rgb(ARROW));
    let w = 9.0;
    let tri = [
        p(tip.0, tip.1),
        p(base.0 + nx * w, base.1 + ny * w),
        p(base.0 - nx * w, base.1 - ny * w),
    ];
    draw_polygon_mut(img, &tri, Rgb(ARROW));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::{Colour, Direction, Hue, StencilInfo};

    fn analysis(theta: f64) -> Analysis {
        Analysis {
            source: "ref.png".into(),
            width: 200,
            height: 100,
            timing: None,
            direction: Direction {
                theta,
                beta: 0.4,
                confidence: 0.9,
                dominant: true,
            },
            entropy: 0.62,
            stencil: StencilInfo {
                threshold: 40,
                foreground: 0.3,
                method: crate::protocol::ThresholdMethod::Otsu,
            },
            colour: Colour {
                average: Some([200, 100, 50]),
                chromatic: 0.5,
                hues: [12.0, 95.0, 180.0, 250.0, 330.0]
                    .into_iter()
                    .map(|degrees| Hue {
                        degrees,
                        weight: 0.2,
                    })
                    .collect(),
            },
            setup: Setup::ThreePoint {
                key_fill_ratio: 2.5,
            },
            raw: None,
            light: None,
        }
    }

    fn images() -> (RgbImage, RgbImage, RgbImage) {
        let reference = RgbImage::from_fn(200, 100, |x, y| Rgb([x as u8, y as u8 * 2, 90]));
        let render = RgbImage::from_fn(160, 90, |x, y| Rgb([(x * 3 / 2) as u8, 40, y as u8]));
        let stencil = RgbImage::from_fn(200, 100, |x, _| Rgb([0, (x / 2) as u8, 200]));
        (reference, render, stencil)
    }

    fn region(img: &RgbImage, (x, y, w, h): (u32, u32, u32, u32)) -> RgbImage {
        image::imageops::crop_imm(img, x, y, w, h).to_image()
    }

    #[test]
    fn tiles_are_the_inputs_scaled_to_the_render_height() {
        let Ok(fonts) = Fonts::system() else {
            panic!("DejaVu Sans is needed for the sheet: install fonts-dejavu-core");
        };
        let (reference, render, stencil) = images();
        let a = analysis(30.0);
        let input = SheetInput {
            reference: Some(&reference),
            render: &render,
            stencil: Some(&stencil),
            analysis: Some(&a),
            rig: None,
            note: None,
            title: "test",
        };
        let l = layout(&input);
        let sheet = draw(&input, &fonts).unwrap();
        assert_eq!(sheet.dimensions(), (l.width, l.height));
        // 200x100 at 90 high is 180 wide; the render is at its own size.
        let r = l.reference.unwrap();
        assert_eq!((r.2, r.3), (180, 90));
        assert_eq!(l.render.2, 160);
        assert_eq!(
            l.width,
            (MARGIN + 180 + GAP + 160 + GAP + 180 + MARGIN).max(MIN_WIDTH)
        );
        assert_eq!(l.height, MARGIN + 3 * LABEL + 90 + GAP + PANEL + MARGIN);
        assert_eq!(region(&sheet, r), tile(&reference, 90));
        assert_eq!(region(&sheet, l.render), render);
        assert_eq!(region(&sheet, l.stencil.unwrap()), tile(&stencil, 90));
        // A tall render is shown at MAX_TILE_HEIGHT.
        assert_eq!(tile_height(1080), MAX_TILE_HEIGHT);
    }

    #[test]
    fn swatches_are_the_analysis_hues() {
        let a = analysis(30.0);
        let (l, sheet) = analysis_sheet(30.0, Some("no reference image"));
        assert_eq!(l.swatches.len(), 5);
        for (&(x, y), hue) in l.swatches.iter().zip(&a.colour.hues) {
            let want = hue_colour(hue.degrees);
            for (dx, dy) in [(1, 1), (SWATCH / 2, SWATCH / 2), (SWATCH - 2, SWATCH - 2)] {
                assert_eq!(
                    sheet.get_pixel(x + dx, y + dy).0,
                    want,
                    "hue {}",
                    hue.degrees
                );
            }
        }
        assert_eq!(hue_colour(0.0), [255, 0, 0]);
        assert_eq!(hue_colour(120.0), [0, 255, 0]);
        assert_eq!(hue_colour(240.0), [0, 0, 255]);
        assert_eq!(hue_colour(60.0), [255, 255, 0]);
        assert_eq!(hue_colour(360.0), [255, 0, 0]);
    }

    #[test]
    fn a_weak_theta_is_marked_uncertain_and_none_says_so() {
        let at = |confidence: f64| {
            theta_line(&crate::protocol::Direction {
                theta: 30.0,
                beta: 0.5,
                confidence,
                dominant: confidence >= crate::analysis::MIN_CONFIDENCE,
            })
        };
        assert_eq!(at(0.5), "θ 30.0° (confidence 0.50)");
        // The example: 0.08 is a direction, but a weak one.
        assert_eq!(at(0.08), "θ 30.0°, uncertain: weak (confidence 0.08)");
        assert_eq!(at(0.03), "θ 30.0°, no dominant light (confidence 0.03)");
    }

    /// A sheet of the test's render with an analysis at `theta` (and `note`), and its
    /// layout.
    fn analysis_sheet(theta: f64, note: Option<&str>) -> (Layout, RgbImage) {
        let fonts = Fonts::system().expect("fonts-dejavu-core");
        let (_, render, _) = images();
        let a = analysis(theta);
        let input = SheetInput {
            reference: None,
            render: &render,
            stencil: None,
            analysis: Some(&a),
            rig: None,
            note,
            title: "t",
        };
        (layout(&input), draw(&input, &fonts).unwrap())
    }

    #[test]
    fn the_arrow_runs_from_the_light_on_the_rim_to_the_centre() {
        // θ 0 (light from the right) and θ 90 (from above): the tail on the rim on θ's
        // side, the head (the wide part) near the centre, as the studio's dial draws it.
        for theta in [0.0, 90.0] {
            let (l, sheet) = analysis_sheet(theta, None);
            let (s, c) = f64::to_radians(theta).sin_cos();
            // The pixel `along` from the centre towards θ and `across` to its left.
            let at = |along: f64, across: f64| {
                let x = f64::from(l.dial.0) + c * along - s * across;
                let y = f64::from(l.dial.1) - s * along - c * across;
                sheet.get_pixel(x.round() as u32, y.round() as u32).0
            };
            let r = f64::from(DIAL_RADIUS);
            let head = f64::from(ARROW_TIP + ARROW_HEAD * 0.75);
            let tail = r - 8.0;
            // The tail: on θ's side, near the rim, only the shaft's width.
            assert_eq!(at(tail, 0.0), ARROW, "θ {theta}: the tail at the rim");
            for across in [-5.0, 5.0] {
                assert_ne!(at(tail, across), ARROW, "θ {theta}: the tail is narrow");
                // The head: near the centre, wider than the shaft.
                assert_eq!(
                    at(head, across),
                    ARROW,
                    "θ {theta}: the head near the centre"
                );
            }
            // Nothing on the other side: the tail is not on the rim opposite θ.
            for d in [tail, head, r / 2.0] {
                assert_ne!(at(-d, 0.0), ARROW, "θ {theta}: opposite θ, at {d}");
            }
            // The tip stops short of the centre, and nothing lies past the rim.
            assert_ne!(at(0.0, 0.0), ARROW, "θ {theta}: the centre is left clear");
            assert_ne!(at(r + 3.0, 0.0), ARROW, "θ {theta}: past the rim");
            if theta == 0.0 {
                // In the image's own pixels: the tail is on the dial's right, not its left.
                let (x, y) = (l.dial.0, l.dial.1);
                let right = sheet.get_pixel(x + DIAL_RADIUS - 8, y).0;
                let left = sheet.get_pixel(x - DIAL_RADIUS + 8, y).0;
                assert_eq!((right == ARROW, left == ARROW), (true, false));
            }
        }
    }

    #[test]
    fn the_arrow_points_along_theta() {
        // Asymmetric angles: none is a mirror of another about either axis.
        for theta in [30.0, 110.0, 200.0, 290.0] {
            let (l, sheet) = analysis_sheet(theta, None);
            let (s, c) = f64::to_radians(theta).sin_cos();
            let at = |d: f64| {
                let x = f64::from(l.dial.0) + c * d;
                let y = f64::from(l.dial.1) - s * d;
                sheet.get_pixel(x.round() as u32, y.round() as u32).0
            };
            let r = f64::from(DIAL_RADIUS);
            for k in [0.3, 0.5, 0.7, 0.85] {
                assert_eq!(at(k * r), ARROW, "θ {theta}: along, at {k}");
                assert_ne!(at(-k * r), ARROW, "θ {theta}: opposite, at {k}");
                // Perpendicular: nothing of the arrow either.
                let x = f64::from(l.dial.0) - s * k * r;
                let y = f64::from(l.dial.1) - c * k * r;
                assert_ne!(
                    sheet.get_pixel(x.round() as u32, y.round() as u32).0,
                    ARROW,
                    "θ {theta}: perpendicular"
                );
            }
        }
    }
}
