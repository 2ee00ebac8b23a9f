//! Building a study's directory (`elum study make`): the images copied into `DIR/images/`
//! under names that say what they are (`set1-input.jpg`, `set1-result.png`,
//! `filler1.jpg`; participants never see them: the server shows images by position), and
//! `DIR/study.json` with the sets, the paper's categories and Likert labels and the seeded
//! queries ([`super::design::orderings`]).
//!
//! Nothing a user wrote is lost: a directory holding answers is never replaced, another
//! study is replaced only when asked (`replace`), and anything else is refused. The new
//! study is written into a temporary directory beside `DIR` and renamed into place, so
//! `DIR` is either the old study or the complete new one.

use super::design::{self, Construction, ImageSet, Study};
use super::store::{self, Store};
use super::StudyError;
use crate::common::files::FileError;

/// What making or reading a study's directory failed with, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum MakeError {
    /// The directory or its `study.json` is not what a study needs.
    #[error("{file}: {source}")]
    Study {
        /// The file or directory concerned.
        file: String,
        /// Why.
        #[source]
        source: StudyError,
    },
    /// A file could not be read or written.
    #[error(transparent)]
    File(#[from] FileError),
}

type Result<T> = std::result::Result<T, MakeError>;

/// An I/O failure on `file`.
fn io_error(file: impl Into<String>, e: &std::io::Error) -> MakeError {
    MakeError::File(FileError::io(file, e))
}
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One image to copy in: its bytes, its file extension and where it came from.
#[derive(Debug, Clone)]
pub struct ImageFile {
    /// The image file's bytes, as read or rendered.
    pub bytes: Vec<u8>,
    /// The file extension its content calls for ([`browser_format`]): `png`, `jpg`, `gif`,
    /// `webp` or `bmp`.
    pub ext: &'static str,
    /// The path given, or how it was made (recorded in `study.json`'s `sources`).
    pub source: String,
}

/// What the directory is made of.
#[derive(Debug, Clone)]
pub struct Plan {
    /// (input, result) per set, named `set1`, `set2`, … in this order.
    pub sets: Vec<(ImageFile, ImageFile)>,
    /// Images rated but in no set, named `filler1`, `filler2`, … in this order.
    pub fillers: Vec<ImageFile>,
    /// How many queries (image orders) to draw.
    pub queries: usize,
    /// The seed the queries are drawn from.
    pub seed: u64,
    /// The study's title (empty: the default title).
    pub title: String,
}

/// What `elum study make` prints (as JSON).
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// The study directory made.
    pub dir: String,
    /// Its `study.json`.
    pub study: String,
    /// How many image sets.
    pub sets: usize,
    /// How many fillers.
    pub fillers: usize,
    /// How many images in all (two per set, plus the fillers).
    pub images: usize,
    /// How many queries.
    pub queries: usize,
    /// The seed the queries were drawn from.
    pub seed: u64,
    /// How each block of queries was built.
    pub construction: Vec<Construction>,
    /// The most queries showing one image at one position (1 when there are at most as
    /// many queries as images).
    pub max_same_position: usize,
    /// Places where an input stands next to its own result (0 unless unavoidable).
    pub adjacent_partners: usize,
    /// The sets whose result was rendered.
    pub rendered: Vec<String>,
}

/// The browser-displayable format of an image, by content: its file extension. Other
/// formats are refused (browsers show neither TIFF nor EXR).
pub fn browser_format(bytes: &[u8]) -> std::result::Result<&'static str, StudyError> {
    use image::ImageFormat as F;
    let format = image::guess_format(bytes)
        .map_err(|_| StudyError::Image("is not an image the study can show".into()))?;
    let ext = match format {
        F::Png => "png",
        F::Jpeg => "jpg",
        F::Gif => "gif",
        F::WebP => "webp",
        F::Bmp => "bmp",
        other => {
            return Err(StudyError::Image(format!(
                "is {other:?}, which browsers do not show; convert it to PNG or JPEG"
            )))
        }
    };
    image::ImageReader::with_format(std::io::Cursor::new(bytes), format)
        .into_dimensions()
        .map_err(|e| StudyError::Image(format!("cannot be decoded: {e}")))?;
    Ok(ext)
}

/// Refuse, before any work, a target `dir` that holds answers, another study (unless
/// `replace`), or anything else.
pub fn check_target(dir: &Path, replace: bool) -> Result<()> {
    let name = dir.display().to_string();
    let failed = |source| MakeError::Study {
        file: name.clone(),
        source,
    };
    if !dir.exists() {
        return Ok(());
    }
    if !dir.is_dir() {
        return Err(MakeError::File(FileError {
            file: name.clone(),
            cause: "is not a directory".into(),
        }));
    }
    let mut entries = std::fs::read_dir(dir).map_err(|e| io_error(&name, &e))?;
    if entries.next().is_none() {
        return Ok(());
    }
    let db = dir.join(store::FILE_NAME);
    let participants = Store::participants_in(&db).map_err(|source| MakeError::Study {
        file: db.display().to_string(),
        source,
    })?;
    if participants > 0 {
        return Err(failed(StudyError::HasAnswers { participants }));
    }
    if !dir.join("study.json").is_file() {
        return Err(failed(StudyError::NotAStudy));
    }
    if !replace {
        return Err(failed(StudyError::Exists));
    }
    Ok(())
}

/// Write the study of `plan` to `dir`.
pub fn write(dir: &Path, plan: &Plan, replace: bool, rendered: Vec<String>) -> Result<Summary> {
    check_target(dir, replace)?;
    let mut study = Study {
        format: design::FORMAT.into(),
        title: plan.title.clone(),
        seed: plan.seed,
        consent: design::default_consent(),
        question: design::DEFAULT_QUESTION.into(),
        sets: Vec::new(),
        fillers: Vec::new(),
        categories: design::paper_categories(),
        likert: design::PAPER_LIKERT.iter().map(|s| s.to_string()).collect(),
        queries: Vec::new(),
        sources: BTreeMap::new(),
    };
    let mut files: Vec<(String, &ImageFile)> = Vec::new();
    for (k, (input, result)) in plan.sets.iter().enumerate() {
        let name = format!("set{}", k + 1);
        let i = format!("{name}-input.{}", input.ext);
        let r = format!("{name}-result.{}", result.ext);
        files.push((i.clone(), input));
        files.push((r.clone(), result));
        study.sets.push(ImageSet {
            name,
            input: i,
            result: r,
        });
    }
    for (j, f) in plan.fillers.iter().enumerate() {
        let name = format!("filler{}.{}", j + 1, f.ext);
        files.push((name.clone(), f));
        study.fillers.push(name);
    }
    for (name, f) in &files {
        study.sources.insert(name.clone(), f.source.clone());
    }
    let images: Vec<String> = study.images().iter().map(|s| s.to_string()).collect();
    let partner = design::partners(study.sets.len(), study.fillers.len());
    let orderings = design::orderings(images.len(), &partner, plan.queries, plan.seed);
    study.queries = orderings
        .queries
        .iter()
        .map(|q| q.iter().map(|&i| images[i].clone()).collect())
        .collect();
    study.check().map_err(|source| MakeError::Study {
        file: dir.join("study.json").display().to_string(),
        source,
    })?;

    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent).map_err(|e| io_error(parent.display().to_string(), &e))?;
    let base = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "study".into());
    let tmp = parent.join(format!(".{base}.elum-make-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let io = |p: &Path| {
        let p = p.display().to_string();
        move |e: std::io::Error| io_error(p, &e)
    };
    let built = (|| -> Result<()> {
        let images_dir = tmp.join("images");
        std::fs::create_dir_all(&images_dir).map_err(io(&images_dir))?;
        for (name, f) in &files {
            let p = images_dir.join(name);
            std::fs::write(&p, &f.bytes).map_err(io(&p))?;
        }
        crate::common::files::write_atomically(
            &tmp.join("study.json"),
            study.to_json().as_bytes(),
        )?;
        if dir.exists() {
            let old = parent.join(format!(".{base}.elum-old-{}", std::process::id()));
            std::fs::rename(dir, &old).map_err(io(dir))?;
            if let Err(e) = std::fs::rename(&tmp, dir) {
                let _ = std::fs::rename(&old, dir);
                return Err(io_error(dir.display().to_string(), &e));
            }
            let _ = std::fs::remove_dir_all(&old);
        } else {
            std::fs::rename(&tmp, dir).map_err(io(dir))?;
        }
        Ok(())
    })();
    if built.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    built?;
    Ok(Summary {
        dir: dir.display().to_string(),
        study: dir.join("study.json").display().to_string(),
        sets: study.sets.len(),
        fillers: study.fillers.len(),
        images: images.len(),
        queries: study.queries.len(),
        seed: plan.seed,
        construction: orderings.construction,
        max_same_position: design::max_same_position(&orderings.queries),
        adjacent_partners: design::adjacent_partners(&orderings.queries, &partner),
        rendered,
    })
}

/// Read and check `DIR/study.json`.
pub fn read_study(dir: &Path) -> Result<Study> {
    let path = dir.join("study.json");
    let file = path.display().to_string();
    let bytes = crate::common::files::read(&path)?;
    let text = std::str::from_utf8(&bytes).map_err(|_| FileError {
        file: file.clone(),
        cause: "is not UTF-8 text".into(),
    })?;
    Study::from_json(text).map_err(|source| MakeError::Study { file, source })
}
