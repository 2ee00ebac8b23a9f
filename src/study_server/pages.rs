//! The study's pages: plain HTML forms, no JavaScript, one style sheet.
//!
//! Keyboard and screen-reader use: every mood category is a `<fieldset>` whose `<legend>`
//! lists its adjectives, and every Likert choice a radio button inside its `<label>`; the
//! document order is the focus order (progress, image, categories in order, the button);
//! the focus ring is always visible; a page shown again for a missing answer says so at
//! the top (`role="alert"`), marks each unanswered category, and puts the focus on the
//! first of them (`autofocus`).
//!
//! Layout: on wide screens the image and the groups side by side, the image sticky; in one
//! column (below 64rem: phones, narrow windows) the image sticks to the top of the view at
//! most 35 % of its height, so it stays in sight while the last group is rated, and the
//! page scrolls focused answers clear of it (`scroll-padding-top`); on phones the groups
//! are compacted. `tests/browser/study.mjs` checks both at 390×844 and 1280×860.

use crate::study::design::Study;
use std::collections::HashMap;
use std::fmt::Write as _;

/// Text made safe for HTML content and attribute values (the XML escapes serve both).
pub fn escape(s: &str) -> String {
    crate::common::xmldom::escape_attr(s)
}

/// The pages' icon: a warm key light's disc on dark, as SVG.
pub const ICON: &str = "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 16 16\">\
<rect width=\"16\" height=\"16\" rx=\"3\" fill=\"#1b1b22\"/>\
<circle cx=\"8\" cy=\"8\" r=\"4.5\" fill=\"#ffb347\"/></svg>\n";

fn document(title: &str, body: &str) -> String {
    format!(
        "<!doctype html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{}</title>\n<link rel=\"icon\" href=\"/favicon.svg\">\n\
         <link rel=\"stylesheet\" href=\"/style.css\">\n</head>\n\
         <body>\n<main>\n{body}</main>\n</body>\n</html>\n",
        escape(title)
    )
}

fn title(study: &Study) -> &str {
    if study.title.trim().is_empty() {
        "A study of moods in images"
    } else {
        &study.title
    }
}

/// The consent page; `error` when it is shown again because consent was not given.
pub fn consent(study: &Study, error: Option<&str>) -> String {
    let mut b = format!("<h1>{}</h1>\n", escape(title(study)));
    if let Some(e) = error {
        let _ = writeln!(b, "<p class=\"error\" role=\"alert\">{}</p>", escape(e));
    }
    for p in &study.consent {
        let _ = writeln!(b, "<p>{}</p>", escape(p));
    }
    let _ = write!(
        b,
        "<p>There are {} images.</p>\n\
         <form method=\"post\" action=\"/start\">\n\
         <p class=\"agree\"><label><input type=\"checkbox\" name=\"consent\" value=\"yes\" \
         required{}> I have read this and agree to take part.</label></p>\n\
         <p><button type=\"submit\">Start</button></p>\n</form>\n",
        study.images().len(),
        if error.is_some() { " autofocus" } else { "" }
    );
    document(title(study), &b)
}

/// What a rating page shows in its radio buttons, and what it reports missing.
pub struct PageState<'a> {
    /// 1-based.
    pub position: usize,
    /// How many images the query has, so how many pages.
    pub total: usize,
    /// category name → the rating chosen (saved, or submitted before an error).
    pub chosen: &'a HashMap<String, u8>,
    /// Categories (indices) left unanswered in a submission; empty on a first showing.
    pub missing: &'a [usize],
    /// The image's pixel size, for the layout.
    pub size: Option<(u32, u32)>,
}

/// The page of one image: the image, and each category with its five Likert choices.
pub fn rating(study: &Study, s: &PageState<'_>) -> String {
    let heading = format!("Image {} of {}", s.position, s.total);
    let mut b = String::new();
    let _ = write!(
        b,
        "<header class=\"progress\">\n<h1 id=\"where\">{heading}</h1>\n\
         <progress aria-labelledby=\"where\" max=\"{}\" value=\"{}\">{heading}</progress>\n\
         </header>\n",
        s.total,
        s.position - 1
    );
    let size = s.size.map_or(String::new(), |(w, h)| {
        format!(" width=\"{w}\" height=\"{h}\"")
    });
    let _ = writeln!(
        b,
        "<div class=\"layout\">\n<figure><img src=\"/page/{}/image\" alt=\"{heading}\"{size}></figure>",
        s.position
    );
    let _ = writeln!(b, "<form method=\"post\" action=\"/page/{}\">", s.position);
    if !s.missing.is_empty() {
        let n = s.missing.len();
        let _ = writeln!(
            b,
            "<p class=\"error\" role=\"alert\">Please answer every group of words: {n} {} \
             still without an answer, marked below.</p>",
            if n == 1 { "is" } else { "are" }
        );
    }
    let _ = writeln!(b, "<p class=\"question\">{}</p>", escape(&study.question));
    let first_missing = s.missing.first().copied();
    for (c, category) in study.categories.iter().enumerate() {
        let missing = s.missing.contains(&c);
        let words = if category.adjectives.is_empty() {
            category.name.clone()
        } else {
            category.adjectives.join(", ")
        };
        let _ = write!(
            b,
            "<fieldset class=\"category{}\">\n<legend>{}</legend>\n",
            if missing { " missing" } else { "" },
            escape(&words)
        );
        if missing {
            let _ = writeln!(
                b,
                "<p class=\"field-error\" id=\"c{c}-error\">Choose one of the five answers.</p>"
            );
        }
        b.push_str("<div class=\"scale\">\n");
        let chosen = s.chosen.get(&category.name).copied();
        for (k, label) in study.likert.iter().enumerate() {
            let value = k + 1;
            let mut attrs = String::new();
            if chosen == Some(value as u8) {
                attrs.push_str(" checked");
            }
            if k == 0 {
                attrs.push_str(" required");
                if first_missing == Some(c) {
                    attrs.push_str(" autofocus");
                }
                if missing {
                    let _ = write!(attrs, " aria-describedby=\"c{c}-error\"");
                }
            }
            let _ = writeln!(
                b,
                "<label><input type=\"radio\" name=\"c{c}\" value=\"{value}\"{attrs}> \
                 <span>{}</span></label>",
                escape(label)
            );
        }
        b.push_str("</div>\n</fieldset>\n");
    }
    let _ = write!(
        b,
        "<p><button type=\"submit\">{}</button></p>\n</form>\n</div>\n",
        if s.position == s.total {
            "Finish"
        } else {
            "Next image"
        }
    );
    document(&format!("{heading} · {}", title(study)), &b)
}

/// The end of the study.
pub fn thanks(study: &Study) -> String {
    document(
        title(study),
        "<h1>Thank you</h1>\n<p>Your answers are saved. You may close this page.</p>\n",
    )
}

/// A short page for a refused request, with a way back into the study.
pub fn refused(heading: &str, message: &str) -> String {
    document(
        heading,
        &format!(
            "<h1>{}</h1>\n<p>{}</p>\n<p><a href=\"/\">Go to the study</a></p>\n",
            escape(heading),
            escape(message)
        ),
    )
}

/// One row of the status page.
pub struct QueryStatus {
    /// Participants who finished this query.
    pub completed: u64,
    /// In progress and seen recently.
    pub active: usize,
    /// In progress but not seen for the abandonment time.
    pub idle: usize,
}

/// The admin's status page: completed responses per query, and the exports.
pub fn status(study: &Study, rows: &[QueryStatus], token: &str) -> String {
    let mut b = format!("<h1>{}: status</h1>\n", escape(title(study)));
    b.push_str(
        "<table>\n<caption>Responses per query</caption>\n<thead><tr><th scope=\"col\">Query</th>\
         <th scope=\"col\">Completed</th><th scope=\"col\">In progress</th>\
         <th scope=\"col\">Idle (abandoned?)</th></tr></thead>\n<tbody>\n",
    );
    for (q, r) in rows.iter().enumerate() {
        let _ = writeln!(
            b,
            "<tr><th scope=\"row\">{}</th><td>{}</td><td>{}</td><td>{}</td></tr>",
            q + 1,
            r.completed,
            r.active,
            r.idle
        );
    }
    let total = |f: &dyn Fn(&QueryStatus) -> u64| rows.iter().map(f).sum::<u64>();
    let _ = writeln!(
        b,
        "</tbody>\n<tfoot><tr><th scope=\"row\">All</th><td>{}</td><td>{}</td><td>{}</td></tr>\
         </tfoot>\n</table>",
        total(&|r| r.completed),
        total(&|r| r.active as u64),
        total(&|r| r.idle as u64)
    );
    let t = escape(token);
    let _ = write!(
        b,
        "<h2>Export</h2>\n<ul>\n\
         <li><a href=\"/admin/export.csv?token={t}\">Long format</a> (completed participants; \
         what <code>elum study stats</code> reads)</li>\n\
         <li><a href=\"/admin/export.csv?token={t}&amp;format=csv-wide\">Wide format</a></li>\n\
         <li><a href=\"/admin/export.csv?token={t}&amp;partial=1\">Long format with partial \
         answers</a></li>\n</ul>\n"
    );
    document("Study status", &b)
}

/// The style sheet.
pub const STYLE: &str = r#":root { color-scheme: light; --ink: #1d1d1f; --muted: #555; --accent: #1f5fb4; --error: #a4161a; }
* { box-sizing: border-box; }
body { margin: 0; font: 17px/1.5 system-ui, "DejaVu Sans", sans-serif; color: var(--ink); background: #f6f6f4; }
main { max-width: 60rem; margin: 0 auto; padding: 1.5rem 1rem 3rem; }
main:has(.layout) { max-width: 90rem; }
.layout { display: grid; grid-template-columns: minmax(0, 1fr); gap: 0 1.5rem; align-items: start; }
h1 { font-size: 1.5rem; margin: 0 0 .75rem; }
.progress { display: flex; align-items: center; gap: 1rem; margin-bottom: 1rem; }
.progress h1 { font-size: 1.1rem; margin: 0; white-space: nowrap; }
progress { flex: 1; height: .8rem; appearance: none; border: 1px solid #8a8a86; border-radius: 4px; background: #e4e4e0; overflow: hidden; }
progress::-webkit-progress-bar { background: #e4e4e0; }
progress::-webkit-progress-value { background: var(--accent); }
progress::-moz-progress-bar { background: var(--accent); }
figure { margin: 0 0 1rem; text-align: center; background: #222; border-radius: 6px; padding: .5rem; }
figure img { max-width: 100%; max-height: 60vh; width: auto; height: auto; display: inline-block; }
.question { font-weight: 600; margin: .5rem 0; }
fieldset { border: 1px solid #c8c8c4; border-radius: 6px; background: #fff; margin: 0 0 .75rem; padding: .5rem .75rem .75rem; }
legend { font-weight: 600; padding: 0 .35rem; }
.scale { display: grid; grid-template-columns: repeat(5, 1fr); gap: .4rem; }
.scale label { display: flex; flex-direction: column; align-items: center; text-align: center; gap: .2rem; padding: .35rem .25rem; border-radius: 4px; font-size: .9rem; cursor: pointer; }
.scale label:hover { background: #eef3fb; }
.scale input { width: 1.2rem; height: 1.2rem; margin: 0; accent-color: var(--accent); }
.scale label:has(input:checked) { background: #dde8f8; }
input:focus-visible, button:focus-visible, a:focus-visible { outline: 3px solid var(--accent); outline-offset: 2px; }
button { font: inherit; font-weight: 600; padding: .6rem 1.6rem; border: 0; border-radius: 6px; background: var(--accent); color: #fff; cursor: pointer; }
button:hover { background: #174a8c; }
.error { color: var(--error); font-weight: 600; border-left: 4px solid var(--error); padding-left: .6rem; }
fieldset.missing { border: 2px solid var(--error); }
.field-error { color: var(--error); margin: 0 0 .3rem; font-size: .9rem; }
.agree label { font-weight: 600; }
.agree input { width: 1.2rem; height: 1.2rem; vertical-align: -.2rem; }
table { border-collapse: collapse; background: #fff; }
caption { text-align: left; font-weight: 600; padding: .3rem 0; }
th, td { border: 1px solid #c8c8c4; padding: .3rem .8rem; text-align: right; }
@media (min-width: 64rem) {
  .layout { grid-template-columns: minmax(0, 1fr) minmax(0, 1fr); }
  .layout figure { position: sticky; top: 1rem; }
  figure img { width: 100%; max-height: calc(100vh - 6rem); object-fit: contain; }
}
/* One column (phones, narrow windows): the image stays at the top, its height capped, while
   the groups scroll beneath it; a focused answer is scrolled clear of it. */
@media (max-width: 63.99rem) {
  html { scroll-padding-top: calc(35vh + 2.5rem); }
  .layout figure { position: sticky; top: 0; z-index: 1; margin-bottom: .75rem; box-shadow: 0 3px 8px rgba(0, 0, 0, .35); }
  figure img { max-height: 35vh; }
}
@media (max-width: 36rem) {
  main { padding: .75rem .75rem 2rem; }
  .progress { margin-bottom: .6rem; }
  fieldset { padding: .3rem .6rem .5rem; margin-bottom: .6rem; }
  legend { font-size: .95rem; line-height: 1.3; }
  .scale { grid-template-columns: 1fr; gap: .1rem; }
  .scale label { flex-direction: row; text-align: left; gap: .6rem; padding: .25rem .4rem; }
}
"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped() {
        assert_eq!(
            escape("<a href=\"x\">'&'</a>"),
            "&lt;a href=&quot;x&quot;&gt;&apos;&amp;&apos;&lt;/a&gt;"
        );
    }
}
