//! Mood studies: ratings and their statistics, making a study's directory, exporting its
//! answers, Figure 4.

use super::analyse::{analyse, AnalyseOptions, Reference};
#[cfg(feature = "figures")]
use super::output::encode_png;
use super::output::{render_request, RenderRequest, RigSource};
use super::place::LightOptions;
use super::scene::load_scene;
use crate::error::{Error, Result};
use crate::render;
use crate::study;
use std::path::{Path, PathBuf};

/// Read a study's ratings in the long format (`participant,image_set,category,group,rating`,
/// optionally `query`; other columns ignored), the columns found by `columns` (our own
/// names: [`study::ratings::Columns::default`]). Comma, semicolon and tab separators, a
/// UTF-8 byte-order mark and CRLF line ends are accepted
/// ([`study::ratings::read_long_with`]).
pub fn read_ratings(
    path: &Path,
    columns: &study::ratings::Columns,
) -> Result<Vec<study::ratings::Rating>> {
    let file = path.display().to_string();
    let bytes = crate::common::files::read(path)?;
    let text = std::str::from_utf8(&bytes).map_err(|_| Error::Io {
        file: file.clone(),
        cause: if bytes.starts_with(&[0xff, 0xfe]) || bytes.starts_with(&[0xfe, 0xff]) {
            "is UTF-16 text; save it as UTF-8 (\"CSV UTF-8\")".into()
        } else {
            "is not UTF-8 text (a CSV file of ratings expected)".into()
        },
    })?;
    study::ratings::read_long_with(text, columns).map_err(|source| Error::Study { file, source })
}

/// Compare the input and result ratings of every image set and category: Mann-Whitney U
/// (Figure 4), the paired Wilcoxon test, effect sizes, Holm and BH adjustments. `file`
/// names the ratings in errors.
pub fn compare_ratings(
    file: &str,
    ratings: &[study::ratings::Rating],
    method: study::stats::Method,
    alpha: f64,
) -> Result<Vec<study::Comparison>> {
    if !(alpha > 0.0 && alpha < 1.0) {
        return Err(Error::invalid_option(
            "alpha",
            format!("must be in (0, 1), got {alpha}"),
        ));
    }
    study::compare(ratings, method, alpha).map_err(|source| Error::Study {
        file: file.to_string(),
        source,
    })
}

/// How `elum study make --render` makes a set's result: the input analysed, the scene lit
/// from it ([`crate::light_scene`]) and rendered ([`render_request`]) as PNG at exposure 0.
#[derive(Debug, Clone, Default)]
pub struct StudyRender {
    /// The scene (`None`: the bundled room with a bust).
    pub scene: Option<PathBuf>,
    /// The renderer's options (size, samples, ...) for every set's result.
    pub options: render::RenderOptions,
}

/// What [`make_study`] builds.
#[derive(Debug, Clone)]
pub struct StudyRequest {
    /// (input, result) per set; a set without a result needs `render`.
    pub sets: Vec<(PathBuf, Option<PathBuf>)>,
    /// Images rated but in no set.
    pub fillers: Vec<PathBuf>,
    /// How many queries (orderings).
    pub queries: usize,
    /// The seed of the orderings (`None`: drawn from the operating system, and recorded).
    pub seed: Option<u64>,
    /// How to render the results that are not given; `None` when every set has one.
    pub render: Option<StudyRender>,
    /// Replace a study already in the directory (never one that has answers).
    pub replace: bool,
    /// The study's title, shown to participants and written into `study.json`.
    pub title: String,
}

/// Build a study's directory (`docs/study.md`): the images copied in (results rendered
/// where asked), and `study.json` with the sets, the paper's categories and Likert labels,
/// and the seeded queries. `progress` hears about each render.
pub fn make_study(
    dir: &Path,
    request: &StudyRequest,
    progress: &mut dyn FnMut(&str),
) -> Result<study::make::Summary> {
    use study::make::{self, ImageFile};
    if request.sets.is_empty() {
        return Err(Error::invalid_option(
            "set",
            "give at least one --set INPUT:RESULT",
        ));
    }
    if request.queries == 0 {
        return Err(Error::invalid_option("queries", "must be at least 1"));
    }
    for (input, result) in &request.sets {
        if result.is_none() && request.render.is_none() {
            return Err(Error::invalid_option(
                "set",
                format!(
                    "{}: no RESULT; give INPUT:RESULT, or --render to render it",
                    input.display()
                ),
            ));
        }
    }
    make::check_target(dir, request.replace)?;
    let read = |path: &Path| -> Result<ImageFile> {
        let bytes = crate::common::files::read(path)?;
        let ext = make::browser_format(&bytes).map_err(|source| Error::Study {
            file: path.display().to_string(),
            source,
        })?;
        Ok(ImageFile {
            bytes,
            ext,
            source: path.display().to_string(),
        })
    };
    let scene = match &request.render {
        Some(r) if request.sets.iter().any(|s| s.1.is_none()) => {
            Some(load_scene(r.scene.as_deref())?)
        }
        _ => None,
    };
    let mut sets = Vec::new();
    let mut rendered = Vec::new();
    for (k, (input, result)) in request.sets.iter().enumerate() {
        let input_file = read(input)?;
        let result_file = match (result, &scene, &request.render) {
            (Some(r), ..) => read(r)?,
            (None, Some(scene), Some(how)) => {
                let name = format!("set{}", k + 1);
                progress(&format!(
                    "{name}: rendering the result of {}",
                    input.display()
                ));
                let reference = Reference::File(input.clone());
                let lighting = analyse(&reference, &AnalyseOptions::default())?.lighting;
                let rig = RigSource::Placed {
                    lighting: &lighting,
                    source: &reference.name(),
                    options: &LightOptions::default(),
                };
                let picture =
                    render_request(scene, &RenderRequest::png(rig, how.options.clone()))?.picture;
                rendered.push(name);
                ImageFile {
                    bytes: picture,
                    ext: "png",
                    source: format!(
                        "rendered by elum from {} on {}",
                        input.display(),
                        scene.name
                    ),
                }
            }
            _ => unreachable!("checked above: a set without a result has a render"),
        };
        sets.push((input_file, result_file));
    }
    let fillers = request
        .fillers
        .iter()
        .map(|f| read(f))
        .collect::<Result<Vec<_>>>()?;
    let seed = match request.seed {
        Some(s) => s,
        None => {
            let mut b = [0u8; 8];
            getrandom::fill(&mut b).map_err(|e| Error::Io {
                file: "the seed".into(),
                cause: format!("no random numbers from the operating system: {e}"),
            })?;
            u64::from_le_bytes(b)
        }
    };
    let plan = make::Plan {
        sets,
        fillers,
        queries: request.queries,
        seed,
        title: request.title.clone(),
    };
    Ok(make::write(dir, &plan, request.replace, rendered)?)
}

/// The answers of the study in `dir` as CSV (`docs/study.md`, "Exporting"): the long format
/// `elum study stats` reads, or one row per participant; finished participants only unless
/// `include_partial`. Works while the study is being served.
pub fn export_study(
    dir: &Path,
    format: study::export::Format,
    include_partial: bool,
) -> Result<Vec<u8>> {
    let study = study::make::read_study(dir)?;
    let path = dir.join(study::store::FILE_NAME);
    let failed = |source| Error::Study {
        file: path.display().to_string(),
        source,
    };
    let store = study::store::Store::open_existing(&path, &study).map_err(failed)?;
    let records = store.records(include_partial).map_err(failed)?;
    study::export::to_csv(&study, &records, format).map_err(failed)
}

/// The files Figure 4 is written as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FigureFormat {
    /// Scalable vector graphics.
    Svg,
    /// A raster PNG (needs the `figures` feature).
    Png,
}

impl FigureFormat {
    /// `.svg` or `.png` (any case).
    pub fn from_path(path: &Path) -> Result<FigureFormat> {
        match crate::common::files::extension(path).as_deref() {
            Some("svg") => Ok(FigureFormat::Svg),
            Some("png") => Ok(FigureFormat::Png),
            _ => Err(Error::Io {
                file: path.display().to_string(),
                cause: "unknown figure format: use a .svg or .png file name".into(),
            }),
        }
    }
}

/// E-Lumination's Figure 4 of `rows` as the bytes of an SVG or PNG file. The PNG needs
/// DejaVu Sans (Debian's `fonts-dejavu-core`).
pub fn write_figure(
    rows: &[study::Comparison],
    alpha: f64,
    format: FigureFormat,
) -> Result<Vec<u8>> {
    let figure = study::figure::layout(rows, alpha);
    match format {
        FigureFormat::Svg => Ok(study::figure::to_svg(&figure).into_bytes()),
        #[cfg(feature = "figures")]
        FigureFormat::Png => {
            let fonts = crate::common::fonts::Fonts::system().map_err(|cause| Error::Draw {
                what: "font".into(),
                cause,
            })?;
            encode_png(&study::figure::to_image(&figure, &fonts))
        }
        #[cfg(not(feature = "figures"))]
        FigureFormat::Png => Err(Error::Draw {
            what: "Figure 4 as PNG".into(),
            cause: "this build draws no pictures (the `figures` feature is off); write .svg".into(),
        }),
    }
}
