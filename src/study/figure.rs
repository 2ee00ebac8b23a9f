//! E-Lumination's Figure 4: one cell per image set (rows) and mood category (columns), with
//! U and p, red where p ≤ α (the moods differ) and green otherwise, and a blue bar showing
//! where U falls in [0, n1·n2/2] (a full bar: the two groups were rated alike).
//!
//! One layout ([`Figure`]: rectangles and text in pixels) is written as SVG by hand and
//! drawn to PNG with `imageproc` and a real font (DejaVu Sans, [`crate::common::fonts`]), so the two
//! files show the same picture.

use super::Comparison;
#[cfg(feature = "figures")]
use crate::common::fonts::Fonts;
use std::fmt::Write as _;

/// Where a text's x coordinate is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Anchor {
    /// `x` is the text's left end.
    Start,
    /// `x` is the text's centre.
    Middle,
    /// `x` is the text's right end.
    End,
}

/// One drawing element, in pixels from the top-left corner.
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    /// A filled rectangle, optionally outlined.
    Rect {
        /// Left edge, pixels.
        x: f32,
        /// Top edge, pixels.
        y: f32,
        /// Width, pixels.
        w: f32,
        /// Height, pixels.
        h: f32,
        /// Fill colour, 8-bit sRGB.
        fill: [u8; 3],
        /// Outline colour, 8-bit sRGB; `None`: no outline.
        stroke: Option<[u8; 3]>,
    },
    /// `y` is the baseline.
    Text {
        /// Where the text is anchored horizontally, pixels ([`Anchor`]).
        x: f32,
        /// Baseline, pixels from the top.
        y: f32,
        /// Font size, pixels.
        size: f32,
        /// Which end or the middle of the text `x` gives.
        anchor: Anchor,
        /// Bold (`font-weight="bold"` in SVG, DejaVu Sans Bold in PNG) rather than regular.
        bold: bool,
        /// Text colour, 8-bit sRGB.
        colour: [u8; 3],
        /// The text itself.
        text: String,
    },
}

/// A laid-out figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Width of the figure, pixels.
    pub width: u32,
    /// Height of the figure, pixels.
    pub height: u32,
    /// The drawing elements, drawn in order (later ones over earlier).
    pub items: Vec<Item>,
}

/// Cell fill where p ≤ α (the input's and the result's moods differ).
pub const RED: [u8; 3] = [0xf2, 0x9e, 0x9a];
/// Cell fill where p > α (no significant difference: the mood was reproduced).
pub const GREEN: [u8; 3] = [0xa9, 0xdc, 0xa3];
/// The U bar.
pub const BLUE: [u8; 3] = [0x1f, 0x5f, 0xb4];
const INK: [u8; 3] = [0x1a, 0x1a, 0x1a];
const TRACK: [u8; 3] = [0xff, 0xff, 0xff];
const GRID: [u8; 3] = [0x55, 0x55, 0x55];

const CELL_W: f32 = 150.0;
const CELL_H: f32 = 74.0;
const MARGIN: f32 = 20.0;

/// Lay out Figure 4 for `rows` (the output of [`super::compare`]) at significance `alpha`.
pub fn layout(rows: &[Comparison], alpha: f64) -> Figure {
    let mut sets: Vec<&str> = Vec::new();
    let mut categories: Vec<&str> = Vec::new();
    for r in rows {
        if !sets.contains(&r.image_set.as_str()) {
            sets.push(&r.image_set);
        }
        if !categories.contains(&r.category.as_str()) {
            categories.push(&r.category);
        }
    }
    let label_w = 20.0
        + sets
            .iter()
            .map(|s| s.chars().count() as f32 * 8.5)
            .fold(80.0, f32::max);
    let top = MARGIN + 34.0 + 28.0;
    let grid_w = categories.len() as f32 * CELL_W;
    let width = (MARGIN * 2.0 + label_w + grid_w).max(560.0);
    let legend_y = top + sets.len() as f32 * CELL_H + 26.0;
    let height = legend_y + 64.0;
    let mut items = vec![Item::Rect {
        x: 0.0,
        y: 0.0,
        w: width,
        h: height,
        fill: [255, 255, 255],
        stroke: None,
    }];
    let text = |x, y, size, anchor, bold, s: String| Item::Text {
        x,
        y,
        size,
        anchor,
        bold,
        colour: INK,
        text: s,
    };
    items.push(text(
        MARGIN,
        MARGIN + 20.0,
        20.0,
        Anchor::Start,
        true,
        format!("Mann-Whitney U tests, input vs result (two-sided, α = {alpha})"),
    ));
    let x0 = MARGIN + label_w;
    for (c, name) in categories.iter().enumerate() {
        items.push(text(
            x0 + (c as f32 + 0.5) * CELL_W,
            top - 10.0,
            15.0,
            Anchor::Middle,
            true,
            name.to_string(),
        ));
    }
    for (s, set) in sets.iter().enumerate() {
        let y = top + s as f32 * CELL_H;
        items.push(text(
            x0 - 12.0,
            y + CELL_H / 2.0 + 5.0,
            15.0,
            Anchor::End,
            true,
            set.to_string(),
        ));
        for (c, category) in categories.iter().enumerate() {
            let x = x0 + c as f32 * CELL_W;
            let Some(r) = rows
                .iter()
                .find(|r| r.image_set == *set && r.category == *category)
            else {
                items.push(Item::Rect {
                    x,
                    y,
                    w: CELL_W,
                    h: CELL_H,
                    fill: [235, 235, 235],
                    stroke: Some(GRID),
                });
                items.push(text(
                    x + CELL_W / 2.0,
                    y + CELL_H / 2.0 + 5.0,
                    13.0,
                    Anchor::Middle,
                    false,
                    "no ratings".into(),
                ));
                continue;
            };
            items.extend(cell(x, y, r, alpha));
        }
    }
    items.extend(legend(MARGIN, legend_y));
    Figure {
        width: width.ceil() as u32,
        height: height.ceil() as u32,
        items,
    }
}

fn cell(x: f32, y: f32, r: &Comparison, alpha: f64) -> Vec<Item> {
    let fill = if r.p <= alpha { RED } else { GREEN };
    let fraction = if r.u_max > 0.0 {
        (r.u / r.u_max).clamp(0.0, 1.0) as f32
    } else {
        0.0
    };
    let (bar_x, bar_y, bar_w, bar_h) = (x + 12.0, y + CELL_H - 20.0, CELL_W - 24.0, 10.0);
    let ink = |y, s: String| Item::Text {
        x: x + CELL_W / 2.0,
        y,
        size: 14.0,
        anchor: Anchor::Middle,
        bold: false,
        colour: INK,
        text: s,
    };
    vec![
        Item::Rect {
            x,
            y,
            w: CELL_W,
            h: CELL_H,
            fill,
            stroke: Some(GRID),
        },
        ink(y + 20.0, format!("U = {}", trim(r.u))),
        ink(y + 38.0, format!("p = {}", p_text(r.p))),
        Item::Rect {
            x: bar_x,
            y: bar_y,
            w: bar_w,
            h: bar_h,
            fill: TRACK,
            stroke: Some(GRID),
        },
        Item::Rect {
            x: bar_x,
            y: bar_y,
            w: bar_w * fraction,
            h: bar_h,
            fill: BLUE,
            stroke: None,
        },
    ]
}

fn legend(x: f32, y: f32) -> Vec<Item> {
    let mut items = Vec::new();
    let mut cx = x;
    for (fill, label) in [
        (RED, "p ≤ α: the moods differ"),
        (GREEN, "p > α: no significant difference"),
    ] {
        items.push(Item::Rect {
            x: cx,
            y: y - 12.0,
            w: 16.0,
            h: 16.0,
            fill,
            stroke: Some(GRID),
        });
        items.push(Item::Text {
            x: cx + 22.0,
            y: y + 1.0,
            size: 13.0,
            anchor: Anchor::Start,
            bold: false,
            colour: INK,
            text: label.into(),
        });
        cx += 270.0;
    }
    items.push(Item::Rect {
        x,
        y: y + 16.0,
        w: 40.0,
        h: 10.0,
        fill: BLUE,
        stroke: Some(GRID),
    });
    items.push(Item::Text {
        x: x + 48.0,
        y: y + 26.0,
        size: 13.0,
        anchor: Anchor::Start,
        bold: false,
        colour: INK,
        text: "U on [0, n1·n2/2]: a full bar means the two groups were rated alike".into(),
    });
    items
}

/// A number without trailing zeros (U is a whole or half number).
fn trim(v: f64) -> String {
    let s = format!("{v:.1}");
    s.strip_suffix(".0").map(str::to_string).unwrap_or(s)
}

/// p with three significant digits, in scientific notation below 0.001.
pub fn p_text(p: f64) -> String {
    if p < 0.001 {
        format!("{p:.2e}")
    } else {
        format!("{p:.3}")
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The figure as an SVG document.
pub fn to_svg(figure: &Figure) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans, Verdana, sans-serif">"#,
        w = figure.width,
        h = figure.height
    );
    for item in &figure.items {
        match item {
            Item::Rect {
                x,
                y,
                w,
                h,
                fill,
                stroke,
            } => {
                let stroke = stroke.map_or(String::new(), |s| {
                    format!(
                        r#" stroke="{}" stroke-width="1""#,
                        crate::common::colour::format_hex(s)
                    )
                });
                let _ = writeln!(
                    out,
                    r#"  <rect x="{x}" y="{y}" width="{w}" height="{h}" fill="{}"{stroke}/>"#,
                    crate::common::colour::format_hex(*fill)
                );
            }
            Item::Text {
                x,
                y,
                size,
                anchor,
                bold,
                colour,
                text,
            } => {
                let anchor = match anchor {
                    Anchor::Start => "start",
                    Anchor::Middle => "middle",
                    Anchor::End => "end",
                };
                let weight = if *bold { r#" font-weight="bold""# } else { "" };
                let _ = writeln!(
                    out,
                    r#"  <text x="{x}" y="{y}" font-size="{size}" text-anchor="{anchor}" fill="{}"{weight}>{}</text>"#,
                    crate::common::colour::format_hex(*colour),
                    escape(text)
                );
            }
        }
    }
    out.push_str("</svg>\n");
    out
}

#[cfg(feature = "figures")]
/// Draw the figure to an RGB image.
pub fn to_image(figure: &Figure, fonts: &Fonts) -> image::RgbImage {
    use imageproc::drawing::{
        draw_filled_rect_mut, draw_hollow_rect_mut, draw_text_mut, text_size,
    };
    use imageproc::rect::Rect;
    let mut img = image::RgbImage::from_pixel(figure.width, figure.height, image::Rgb([255; 3]));
    for item in &figure.items {
        match item {
            Item::Rect {
                x,
                y,
                w,
                h,
                fill,
                stroke,
            } => {
                let (wi, hi) = (w.round() as u32, h.round() as u32);
                if wi == 0 || hi == 0 {
                    continue;
                }
                let rect = Rect::at(x.round() as i32, y.round() as i32).of_size(wi, hi);
                draw_filled_rect_mut(&mut img, rect, image::Rgb(*fill));
                if let Some(s) = stroke {
                    draw_hollow_rect_mut(&mut img, rect, image::Rgb(*s));
                }
            }
            Item::Text {
                x,
                y,
                size,
                anchor,
                bold,
                colour,
                text,
            } => {
                let font = if *bold { fonts.bold() } else { fonts.regular() };
                let scale = ab_glyph::PxScale::from(*size * 1.0);
                let (tw, _) = text_size(scale, font, text);
                let left = match anchor {
                    Anchor::Start => *x,
                    Anchor::Middle => *x - tw as f32 / 2.0,
                    Anchor::End => *x - tw as f32,
                };
                // imageproc places the top of the line box; the layout gives the baseline.
                let ascent = {
                    use ab_glyph::{Font, ScaleFont};
                    font.as_scaled(scale).ascent()
                };
                draw_text_mut(
                    &mut img,
                    image::Rgb(*colour),
                    left.round() as i32,
                    (*y - ascent).round() as i32,
                    scale,
                    font,
                    text,
                );
            }
        }
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(set: &str, category: &str, u: f64, p: f64) -> Comparison {
        Comparison {
            image_set: set.into(),
            category: category.into(),
            n1: 10,
            n2: 10,
            u1: u,
            u,
            u_max: 50.0,
            p,
            method: "asymptotic",
            rank_biserial: 0.0,
            p_holm: p,
            p_bh: p,
            significant: p <= 0.05,
            wilcoxon: None,
        }
    }

    fn rects_with(figure: &Figure, colour: [u8; 3]) -> Vec<(f32, f32, f32)> {
        figure
            .items
            .iter()
            .filter_map(|i| match i {
                Item::Rect { x, y, w, fill, .. } if *fill == colour => Some((*x, *y, *w)),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn cells_are_red_where_p_is_at_most_alpha_and_bars_follow_u() {
        let rows = [
            row("set1", "Joyful", 50.0, 0.9),
            row("set1", "Sad", 10.0, 0.05),
            row("set2", "Joyful", 25.0, 0.2),
        ];
        let f = layout(&rows, 0.05);
        let cells = |c| rects_with(&f, c).iter().filter(|r| r.2 == CELL_W).count();
        assert_eq!(cells(RED), 1, "p = 0.05 is significant (p ≤ α)");
        assert_eq!(cells(GREEN), 2);
        let bars = rects_with(&f, BLUE);
        // Three cells plus the legend's sample bar; cell bars in row-major order.
        let track = CELL_W - 24.0;
        let widths: Vec<f32> = bars.iter().take(3).map(|b| b.2).collect();
        assert_eq!(widths, vec![track, track * 0.2, track * 0.5]);
        // The missing cell (set2, Sad) is drawn as such.
        assert!(f
            .items
            .iter()
            .any(|i| matches!(i, Item::Text { text, .. } if text == "no ratings")));
    }

    #[test]
    fn svg_escapes_text_and_parses() {
        let rows = [row("a<b & \"c\"", "Tender", 12.5, 0.0004)];
        let svg = to_svg(&layout(&rows, 0.05));
        let doc = roxmltree::Document::parse(&svg).expect("well-formed SVG");
        let texts: Vec<&str> = doc
            .descendants()
            .filter(|n| n.has_tag_name("text"))
            .filter_map(|n| n.text())
            .collect();
        assert!(texts.contains(&"a<b & \"c\""), "{texts:?}");
        assert!(texts.contains(&"U = 12.5"), "{texts:?}");
        assert!(texts.contains(&"p = 4.00e-4"), "{texts:?}");
    }

    #[test]
    fn png_has_the_cell_colours_where_the_layout_puts_them() {
        let Ok(fonts) = Fonts::system() else {
            panic!("DejaVu Sans is needed for the PNG figure: install fonts-dejavu-core");
        };
        let rows = [
            row("set1", "Joyful", 50.0, 0.9),
            row("set1", "Sad", 5.0, 0.01),
        ];
        let f = layout(&rows, 0.05);
        let img = to_image(&f, &fonts);
        assert_eq!((img.width(), img.height()), (f.width, f.height));
        let red = rects_with(&f, RED)[0];
        let green = rects_with(&f, GREEN)[0];
        // Just inside each cell's top-left corner, clear of text.
        let at = |(x, y, _): (f32, f32, f32)| img.get_pixel(x as u32 + 3, y as u32 + 3).0;
        assert_eq!(at(red), RED);
        assert_eq!(at(green), GREEN);
        // Text was drawn: the title row holds dark pixels.
        let dark = (0..f.width)
            .filter(|&x| img.get_pixel(x, 30).0.iter().all(|&c| c < 80))
            .count();
        assert!(dark > 20, "{dark} dark pixels in the title row");
    }
}
