//! `elum study`: the statistics and Figure 4 of a mood user study (E-Lumination §4).

use super::{output, Stop};
use elumination::study::stats::Method;
use elumination::FigureFormat;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Mood user studies: compare how input images and the renders of their lit scenes are
/// rated (docs/study.md).
#[derive(clap::Args)]
pub struct StudyArgs {
    #[command(subcommand)]
    command: StudyCommand,
}

#[derive(clap::Subcommand)]
enum StudyCommand {
    /// Test, for every image set and mood category, whether the input's and the result's
    /// ratings differ: two-sided Mann-Whitney U (the paper's test), the paired Wilcoxon
    /// signed-rank test, the rank-biserial correlation, Holm- and BH-adjusted p.
    #[command(
        after_help = "RATINGS is the long format: one row per rating with the columns \
participant,query,image_set,category,group,rating (group: input or result; rating: 1-5); \
other columns are ignored.\n\nJSON output: an array with one object per image set and \
category: image_set, category, n1, n2, u1 (scipy's mannwhitneyu(input, result).statistic), u \
(min(U1, n1*n2 - U1), the paper's Figure 4), u_max (n1*n2/2), p, method, rank_biserial, \
p_holm, p_bh, significant (p <= alpha), wilcoxon {pairs, statistic, p, method}.\n\n\
Examples:\n  elum study stats ratings.csv\n  elum study stats ratings.csv --format table --alpha 0.01\n  \
elum study stats ratings.csv --method exact -o stats.json"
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
        StudyCommand::Stats(a) => stats(&a),
        StudyCommand::Figure(a) => figure(&a),
    })
}

fn compare(c: &Common) -> Result<Vec<elumination::study::Comparison>, Stop> {
    let ratings = elumination::read_ratings(&c.ratings)?;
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
        StatsFormat::Table => elumination::study::table(&rows),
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
