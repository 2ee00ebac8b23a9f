//! The fonts of the drawn pictures: DejaVu Sans, regular and bold, read from the system
//! (Debian's `fonts-dejavu-core`), for the study's figure ([`crate::study::figure`]) and the
//! render's contact sheet ([`crate::sheet`]).

/// Where [`Fonts::system`] looks for DejaVu Sans (Debian's `fonts-dejavu-core`).
pub const FONT_PATHS: [(&str, &str); 2] = [
    (
        "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
        "/usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf",
    ),
    (
        "/usr/share/fonts/dejavu/DejaVuSans.ttf",
        "/usr/share/fonts/dejavu/DejaVuSans-Bold.ttf",
    ),
];

/// The regular and bold fonts for PNG text.
pub struct Fonts {
    regular: ab_glyph::FontVec,
    bold: ab_glyph::FontVec,
}

impl Fonts {
    /// DejaVu Sans from the system, or a message saying what to install.
    pub fn system() -> Result<Fonts, String> {
        for (regular, bold) in FONT_PATHS {
            if let (Ok(r), Ok(b)) = (std::fs::read(regular), std::fs::read(bold)) {
                let load = |bytes, path: &str| {
                    ab_glyph::FontVec::try_from_vec(bytes)
                        .map_err(|e| format!("{path}: not a usable font: {e}"))
                };
                return Ok(Fonts {
                    regular: load(r, regular)?,
                    bold: load(b, bold)?,
                });
            }
        }
        Err("no DejaVu Sans font found for the PNG: install Debian's fonts-dejavu-core".into())
    }

    /// DejaVu Sans.
    pub fn regular(&self) -> &ab_glyph::FontVec {
        &self.regular
    }

    /// DejaVu Sans Bold.
    pub fn bold(&self) -> &ab_glyph::FontVec {
        &self.bold
    }
}
