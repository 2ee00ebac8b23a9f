//! `elum study`: mood user studies (E-Lumination §4): building one, serving it, exporting
//! its answers, their statistics and Figure 4.

use super::{output, Stop};
use elumination::study::export::Format as ExportFormat;
use elumination::study::ratings::Columns;
use elumination::study::stats::Method;
use elumination::{FigureFormat, StudyRender, StudyRequest};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

/// Mood user studies: compare how input images and the renders of their lit scenes are
/// rated (docs/study.md).
#[derive(clap::Args)]
pub struct StudyArgs {
    #[command(subcommand)]
    command: StudyCommand,
}

#[derive(clap::Subcommand)]
enum StudyCommand {
    /// Build a study: copy the images into DIR and write DIR/study.json with the sets, the
    /// paper's six mood categories and five Likert labels, and N seeded queries (orderings).
    #[command(after_help = MAKE_HELP)]
    Make(MakeArgs),
    /// Serve a study's questionnaire over HTTP: a consent page, one page per image, a
    /// thank-you page; answers committed to DIR/answers.sqlite page by page.
    #[command(after_help = SERVE_HELP)]
    Serve(ServeArgs),
    /// Export a study's answers as CSV: the long format `elum study stats` reads, or one
    /// row per participant.
    #[command(after_help = EXPORT_HELP)]
    Export(ExportArgs),
    /// Test, for every image set and mood category, whether the input's and the result's
    /// ratings differ: two-sided Mann-Whitney U (the paper's test), the paired Wilcoxon
    /// signed-rank test, the rank-biserial correlation, Holm- and BH-adjusted p.
    #[command(
        after_help = "RATINGS is the long format: one row per rating with the columns \
participant,image_set,category,group,rating and optionally query (group: input or result; \
rating: 1-5); other columns are ignored. Names are matched in any case and order; the \
separator (comma, semicolon or tab) is found from the header; a UTF-8 byte-order mark and \
CRLF line ends are fine. Another survey tool's names map to ours with --columns \
OURS=THEIRS,... (ours: participant, query, image_set, category, group, rating).\n\nJSON output: an array with one object per image set and \
category: image_set, category, n1, n2, u1 (scipy's mannwhitneyu(input, result).statistic), u \
(min(U1, n1*n2 - U1), the paper's Figure 4), u_max (n1*n2/2), p, method, rank_biserial, \
p_holm, p_bh, significant (p <= alpha), wilcoxon {pairs, statistic, p, method}.\n\n\
Examples:\n  elum study stats ratings.csv\n  elum study stats ratings.csv --format table --alpha 0.01\n  \
elum study stats ratings.csv --method exact -o stats.json\n  \
elum study stats survey.csv --columns participant=resp_id,image_set=stimulus"
    )]
    Stats(StatsArgs),
    /// Draw the paper's Figure 4: U and p per image set (rows) and category (columns), red
    /// where p <= alpha, green otherwise, a blue bar for U on [0, n1*n2/2].
    #[command(
        after_help = "Examples:\n  elum study figure ratings.csv -o fig.svg\n  \
elum study figure ratings.csv -o fig.png --alpha 0.01"
    )]
    Figure(FigureArgs),
}

const MAKE_HELP: &str = "Each set is an input image (a photograph, a film frame) and the \
render of its automatically lit scene. Images are copied into DIR/images/ as set1-input.jpg, \
set1-result.png, filler1.jpg, ...; participants never see these names. Browsers must show them: \
PNG, JPEG, GIF, WebP or BMP.\n\nOrderings: every query shows every image once, in a seeded \
random order; no image stands at the same position in two queries (when N is at most the \
number of images) and no input next to its own result (whenever possible). study.json may be \
edited before serving: the title, the consent text, the question, the adjectives and the \
Likert labels' wording.\n\nA DIR that holds answers is never replaced; another study only \
with --replace; anything else is refused. Prints a JSON summary: dir, study, sets, fillers, \
images, queries, seed, construction, max_same_position, adjacent_partners, rendered. \
docs/study.md.\n\nExamples:\n  elum study make --set photo1.jpg:render1.png --set \
frame2.png:render2.png --filler extra.jpg -o study\n  elum study make --set photo1.jpg --set \
photo2.jpg --render --scene set.glb --queries 5 --seed 7 -o study";

const SERVE_HELP: &str = "Participants open http://ADDR/. Each gets a random id in a cookie \
(nothing else about them is stored: no IP address, no browser, no time) and the query with \
the fewest completed responses, counting those in progress (seen within --abandon-after). \
Every page's answers are committed before the next page is sent; a reload or a return with \
the same browser continues where the participant was.\n\nAt start it prints two lines on \
stdout: `elum study: participants: URL` and `elum study: admin: URL?token=TOKEN`. The token \
(new at every start) guards /admin (completed responses per query), /admin/status.json and \
/admin/export.csv (?format=csv|csv-wide, &partial=1). Binds to loopback unless --public is \
given; for a public study put it behind an HTTPS reverse proxy.\n\nIt answers only to the \
loopback names (localhost, 127.0.0.1, [::1]), its bound address and --allowed-host names (a \
foreign Host gets 421: DNS rebinding), and refuses form posts from another site's pages \
(403). docs/study.md.\n\n\
Examples:\n  elum study serve study\n  elum study serve study --http 0.0.0.0:8090 --public\n  \
elum study serve study --allowed-host study.example.org   # behind a reverse proxy";

const EXPORT_HELP: &str = "csv (long): one row per rating of a set's image, columns \
participant,query,image_set,category,group,rating (query 1-based, group input or result, \
rating 1-5): what `elum study stats` and `elum study figure` read. Fillers are in no set and \
appear only in csv-wide. csv-wide: one row per participant: participant,query,completed, then \
SET/input/CATEGORY, SET/result/CATEGORY and filler/IMAGE/CATEGORY columns (empty where \
unanswered). Participants are ordered by their random id. Safe while the study is being \
served. docs/study.md.\n\nExamples:\n  elum study export study -o ratings.csv\n  \
elum study export study --format csv-wide --include-partial -o wide.csv";

/// `INPUT:RESULT`, or `INPUT` alone (for --render).
fn parse_set(text: &str) -> Result<(PathBuf, Option<PathBuf>), String> {
    match text.rsplit_once(':') {
        Some((i, r)) if !i.is_empty() && !r.is_empty() => {
            Ok((PathBuf::from(i), Some(PathBuf::from(r))))
        }
        Some(_) => Err(format!(
            "\"{text}\" is not INPUT:RESULT (or INPUT with --render)"
        )),
        None if text.is_empty() => Err("an empty set".into()),
        None => Ok((PathBuf::from(text), None)),
    }
}

#[derive(clap::Args)]
struct MakeArgs {
    /// An image set: the input image and its result render, INPUT:RESULT; with --render,
    /// INPUT alone to render the result. Repeat for each set (named set1, set2, ... in
    /// this order). Paths with ':' in them cannot be given.
    #[arg(long = "set", value_name = "INPUT:RESULT", required = true, value_parser = parse_set)]
    sets: Vec<(PathBuf, Option<PathBuf>)>,
    /// An image rated but in no set (the paper's extra images). Repeatable.
    #[arg(long = "filler", value_name = "IMAGE")]
    fillers: Vec<PathBuf>,
    /// How many queries (orderings of the images); participants answer one each.
    #[arg(long, value_name = "N", default_value_t = 5)]
    queries: usize,
    /// Seed of the orderings (default: drawn at random; study.json records it).
    #[arg(long, value_name = "S")]
    seed: Option<u64>,
    /// Render the result of each set given as INPUT alone: analyse the input, light the
    /// scene from it (as `elum rig`) and render it (as `elum render`) to PNG.
    #[arg(long)]
    render: bool,
    /// With --render: the scene to light and render (scene XML, glTF or GLB; default: the
    /// bundled room with a bust).
    #[arg(long, value_name = "FILE", requires = "render")]
    scene: Option<PathBuf>,
    /// With --render: the render's size in pixels, WIDTHxHEIGHT.
    #[arg(long, value_name = "WxH", default_value = "960x540", value_parser = super::render::parse_size)]
    size: (u32, u32),
    /// The study's title, shown on its pages.
    #[arg(long, value_name = "TEXT", default_value = "")]
    title: String,
    /// Replace a study already in DIR (never one that has answers).
    #[arg(long)]
    replace: bool,
    /// The study directory to create.
    #[arg(short, long = "output", value_name = "DIR", required = true)]
    output: PathBuf,
}

#[derive(clap::Args)]
struct ServeArgs {
    /// The study directory (made by `elum study make`).
    #[arg(value_name = "DIR")]
    dir: PathBuf,
    /// Address to listen on.
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:8090")]
    http: SocketAddr,
    /// Allow an address other than loopback (anyone who can reach it can take part).
    #[arg(long)]
    public: bool,
    /// Also answer to this host name (repeatable): a reverse proxy's or the machine's name.
    /// The loopback names and the bound address are always allowed; any other Host gets
    /// 421.
    #[arg(long = "allowed-host", value_name = "NAME")]
    allowed_hosts: Vec<String>,
    /// Minutes after which a participant not seen again no longer counts as in progress
    /// when queries are assigned (their answers are kept; they can still come back).
    #[arg(long, value_name = "MINUTES", default_value_t = 30)]
    abandon_after: u64,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum ExportFormatArg {
    /// Long: one row per rating (what `elum study stats` reads).
    Csv,
    /// Wide: one row per participant.
    CsvWide,
}

#[derive(clap::Args)]
struct ExportArgs {
    /// The study directory.
    #[arg(value_name = "DIR")]
    dir: PathBuf,
    /// Output layout.
    #[arg(long, value_enum, default_value = "csv")]
    format: ExportFormatArg,
    /// Also export participants who have not finished (default: completed ones only).
    #[arg(long)]
    include_partial: bool,
    /// Write to FILE instead of standard output (replaced only once complete).
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
}

/// How p is computed for the Mann-Whitney U test.
#[derive(Clone, Copy, clap::ValueEnum)]
enum MethodArg {
    /// scipy's rule: exact when a group has at most 8 ratings and there are no ties,
    /// otherwise the normal approximation.
    Auto,
    /// The exact distribution of U (as scipy's method='exact', which ignores ties).
    Exact,
    /// The normal approximation with the tie and continuity corrections.
    Asymptotic,
}

impl From<MethodArg> for Method {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Auto => Method::Auto,
            MethodArg::Exact => Method::Exact,
            MethodArg::Asymptotic => Method::Asymptotic,
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum StatsFormat {
    /// An array of objects, one per image set and category.
    Json,
    /// An aligned text table; significant rows end with `*`.
    Table,
}

#[derive(clap::Args)]
struct Common {
    /// The ratings, in the long format (see below).
    #[arg(value_name = "RATINGS.csv")]
    ratings: PathBuf,
    /// How p is computed.
    #[arg(long, value_enum, default_value = "auto")]
    method: MethodArg,
    /// Significance level, in (0, 1).
    #[arg(long, value_name = "A", default_value_t = 0.05)]
    alpha: f64,
    /// Read the long format's columns from another tool's names: OURS=THEIRS pairs,
    /// comma-separated, e.g. participant=resp_id,image_set=stimulus. Ours are participant,
    /// query, image_set, category, group and rating; those not named keep their own name.
    #[arg(long, value_name = "OURS=THEIRS,...", value_parser = parse_columns)]
    columns: Option<Columns>,
}

/// `--columns`, checked by the library: an unknown key is named with the valid ones.
fn parse_columns(text: &str) -> Result<Columns, String> {
    Columns::parse(text).map_err(|e| e.to_string())
}

#[derive(clap::Args)]
struct StatsArgs {
    #[command(flatten)]
    common: Common,
    /// Output format.
    #[arg(long, value_enum, default_value = "json")]
    format: StatsFormat,
    /// Write to FILE instead of standard output (replaced only once complete; never the
    /// ratings file).
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
}

#[derive(clap::Args)]
struct FigureArgs {
    #[command(flatten)]
    common: Common,
    /// The figure: .svg, or .png (drawn with DejaVu Sans).
    #[arg(short, long, value_name = "FILE", required = true)]
    output: PathBuf,
}

pub fn run(args: StudyArgs) -> ExitCode {
    super::finish(match args.command {
        StudyCommand::Make(a) => make(&a),
        StudyCommand::Serve(a) => serve(&a),
        StudyCommand::Export(a) => export(&a),
        StudyCommand::Stats(a) => stats(&a),
        StudyCommand::Figure(a) => figure(&a),
    })
}

fn compare(c: &Common) -> Result<Vec<elumination::study::Comparison>, Stop> {
    let ratings = elumination::read_ratings(&c.ratings, &c.columns.clone().unwrap_or_default())?;
    let name = c.ratings.display().to_string();
    Ok(elumination::compare_ratings(
        &name,
        &ratings,
        c.method.into(),
        c.alpha,
    )?)
}

fn stats(a: &StatsArgs) -> Result<ExitCode, Stop> {
    output::refuse_inputs(a.output.as_deref(), &[a.common.ratings.as_path()])?;
    let rows = compare(&a.common)?;
    let text = match a.format {
        StatsFormat::Json => {
            let mut t = serde_json::to_string_pretty(&rows)
                .map_err(|e| Stop::Usage(format!("cannot write the results: {e}")))?;
            t.push('\n');
            t
        }
        StatsFormat::Table => elumination::study::table(&rows, a.common.alpha),
    };
    output::write(a.output.as_deref(), text.as_bytes())?;
    Ok(ExitCode::SUCCESS)
}

fn figure(a: &FigureArgs) -> Result<ExitCode, Stop> {
    let inputs: [&Path; 1] = [a.common.ratings.as_path()];
    output::refuse_inputs(Some(&a.output), &inputs)?;
    let format = FigureFormat::from_path(&a.output).map_err(|e| Stop::Usage(e.to_string()))?;
    let rows = compare(&a.common)?;
    let bytes = elumination::write_figure(&rows, a.common.alpha, format)?;
    output::write(Some(&a.output), &bytes)?;
    Ok(ExitCode::SUCCESS)
}

fn make(a: &MakeArgs) -> Result<ExitCode, Stop> {
    let render = a.render.then(|| StudyRender {
        scene: a.scene.clone(),
        options: elumination::render::RenderOptions {
            width: a.size.0,
            height: a.size.1,
            ..Default::default()
        },
    });
    let request = StudyRequest {
        sets: a.sets.clone(),
        fillers: a.fillers.clone(),
        queries: a.queries,
        seed: a.seed,
        render,
        replace: a.replace,
        title: a.title.clone(),
    };
    let summary = elumination::make_study(&a.output, &request, &mut |m| {
        super::warn(None, None, m);
    })?;
    if summary.adjacent_partners > 0 {
        super::warn(
            None,
            None,
            &format!(
                "{} places where an input stands next to its own result: with so few images \
                 it cannot be avoided",
                summary.adjacent_partners
            ),
        );
    }
    let mut text = serde_json::to_string_pretty(&summary)
        .map_err(|e| Stop::Usage(format!("cannot write the summary: {e}")))?;
    text.push('\n');
    output::stdout(text.as_bytes())?;
    Ok(ExitCode::SUCCESS)
}

fn serve(a: &ServeArgs) -> Result<ExitCode, Stop> {
    super::check_reach(
        "--http",
        a.http,
        a.public,
        "anyone who can reach it can take part in the study",
    )?;
    if a.abandon_after == 0 {
        return Err(Stop::Usage(
            "--abandon-after: must be at least 1 minute".into(),
        ));
    }
    elumination::serving::Hosts::new(&a.allowed_hosts)
        .map_err(|e| Stop::Usage(format!("--allowed-host: {e}")))?;
    let config = elumination::study_server::Config {
        http: a.http,
        abandon_after: Duration::from_secs(a.abandon_after.saturating_mul(60)),
        allowed_hosts: a.allowed_hosts.clone(),
        ..Default::default()
    };
    elumination::study_server::serve(&a.dir, &config, |at| {
        println!("elum study: participants: http://{}/", at.http);
        println!(
            "elum study: admin: http://{}/admin?token={}",
            at.http, at.token
        );
    })?;
    Ok(ExitCode::SUCCESS)
}

fn export(a: &ExportArgs) -> Result<ExitCode, Stop> {
    let db = a.dir.join(elumination::study::store::FILE_NAME);
    let study = a.dir.join("study.json");
    output::refuse_inputs(a.output.as_deref(), &[db.as_path(), study.as_path()])?;
    let format = match a.format {
        ExportFormatArg::Csv => ExportFormat::Long,
        ExportFormatArg::CsvWide => ExportFormat::Wide,
    };
    let bytes = elumination::export_study(&a.dir, format, a.include_partial)?;
    output::write(a.output.as_deref(), &bytes)?;
    Ok(ExitCode::SUCCESS)
}
