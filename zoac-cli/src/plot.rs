//! `zoac plot` (learning curves: mean and 95 % interval over the runs of each label) and
//! `zoac plot-policy` (the action map of a policy over a 2-D observation space, with
//! trajectories drawn on it: the paper's Fig. 3 for MountainCarContinuous).

use crate::config::RunConfig;
use crate::error::{CliError, Result};
use crate::evaluate::Loaded;
use crate::rundir::{self, Metrics};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;
use zoac_core::seed::{Stream, derive_seed};
use zoac_core::{Env, EnvFactory, Policy};

/// A curve: `(env_steps, eval_return)` points.
type Curve = Vec<(f64, f64)>;

/// Points of the common grid the curves are interpolated onto.
const GRID: usize = 200;
/// Font family used for all text.
const FONT: &str = "sans-serif";
/// Where TrueType fonts are looked for (after `ZOAC_FONT`).
const FONT_CANDIDATES: [&str; 6] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/liberation-sans/LiberationSans-Regular.ttf",
    "/Library/Fonts/Arial.ttf",
];

/// Registers a TrueType font for plot text once (`ZOAC_FONT` or a usual system path).
fn ensure_font(out: &Path) -> Result<()> {
    static DONE: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    let r = DONE.get_or_init(|| {
        let mut paths: Vec<String> = Vec::new();
        if let Ok(p) = std::env::var("ZOAC_FONT") {
            paths.push(p);
        }
        paths.extend(FONT_CANDIDATES.iter().map(|s| s.to_string()));
        for p in &paths {
            if let Ok(bytes) = std::fs::read(p) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font(FONT, FontStyle::Normal, bytes).is_ok() {
                    return Ok(());
                }
            }
        }
        Err("no TrueType font found for the plot's text; set ZOAC_FONT=/path/to/font.ttf".into())
    });
    r.clone().map_err(|reason| CliError::Plot {
        path: out.display().to_string(),
        reason,
    })
}

fn plot_err(out: &Path) -> impl Fn(String) -> CliError + '_ {
    move |reason| CliError::Plot {
        path: out.display().to_string(),
        reason,
    }
}

/// Which backend an output name asks for.
enum Format {
    Png,
    Svg,
}

/// The backend for `out`, once its folder is known to exist ([`check_out_folder`]).
fn format_of(out: &Path) -> Result<Format> {
    let format = match out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("png") => Ok(Format::Png),
        Some("svg") => Ok(Format::Svg),
        _ => Err(CliError::invalid(
            "--out",
            out.display(),
            "must end in .png or .svg",
        )),
    }?;
    check_out_folder(out)?;
    Ok(format)
}

/// Refuses an output file whose folder does not exist (the backends would fail only when
/// writing, after the drawing, with an i/o error that names neither the file nor the folder).
fn check_out_folder(out: &Path) -> Result<()> {
    let Some(folder) = out.parent().filter(|p| !p.as_os_str().is_empty()) else {
        return Ok(());
    };
    if folder.is_dir() {
        return Ok(());
    }
    let reason = if folder.exists() {
        format!("{} is not a folder", folder.display())
    } else {
        format!("its folder {} does not exist", folder.display())
    };
    Err(CliError::invalid("--out", out.display(), reason))
}

/// Two-sided 95 % Student-t quantiles for 1..=30 degrees of freedom.
const T95: [f64; 30] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
    2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
    2.052, 2.048, 2.045, 2.042,
];

/// Mean and half-width of the 95 % confidence interval of the mean (Student t).
pub fn mean_ci95(xs: &[f64]) -> (f64, f64) {
    let n = xs.len();
    if n == 0 {
        return (f64::NAN, 0.0);
    }
    let m = xs.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return (m, 0.0);
    }
    let var = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1) as f64;
    let t = T95.get(n - 2).copied().unwrap_or(1.96);
    (m, t * (var / n as f64).sqrt())
}

/// Linear interpolation of a curve (x increasing) at `x` (clamped to its ends).
pub fn interp(curve: &[(f64, f64)], x: f64) -> f64 {
    let (Some(first), Some(last)) = (curve.first(), curve.last()) else {
        return f64::NAN;
    };
    if x <= first.0 {
        return first.1;
    }
    if x >= last.0 {
        return last.1;
    }
    for w in curve.windows(2) {
        if let [a, b] = w
            && x <= b.0
        {
            let t = if b.0 > a.0 {
                (x - a.0) / (b.0 - a.0)
            } else {
                1.0
            };
            return a.1 + t * (b.1 - a.1);
        }
    }
    last.1
}

/// One label's curve: grid, mean, lower and upper bounds, and the number of runs.
pub struct Band {
    /// Legend label.
    pub label: String,
    /// Runs averaged.
    pub runs: usize,
    /// `(x, mean, low, high)`.
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// What the shaded region around a mean curve shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Spread {
    /// The 95 % confidence interval of the mean (Student t; very wide for 2–3 runs).
    Ci95,
    /// The lowest and the highest run.
    Range,
}

impl Spread {
    /// From the command line's `--band` value.
    ///
    /// # Errors
    /// [`CliError::Invalid`] for anything but `ci95` or `range`.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "ci95" => Ok(Spread::Ci95),
            "range" => Ok(Spread::Range),
            _ => Err(CliError::invalid("--band", s, "ci95 or range")),
        }
    }

    fn describe(self) -> &'static str {
        match self {
            Spread::Ci95 => "mean, 95 % interval over runs",
            Spread::Range => "mean, lowest and highest run",
        }
    }
}

/// Whether plotters can put `v` on an axis (its tick search overflows near `f64::MAX`).
fn plottable(v: f64) -> bool {
    v.is_finite() && v.abs() <= 1e300
}

/// Mean and spread over `curves` on a common grid (the steps all runs reached).
pub fn band(label: String, curves: &[Vec<(f64, f64)>], spread: Spread) -> Band {
    let lo = curves
        .iter()
        .filter_map(|c| c.first().map(|p| p.0))
        .fold(f64::NEG_INFINITY, f64::max);
    let hi = curves
        .iter()
        .filter_map(|c| c.last().map(|p| p.0))
        .fold(f64::INFINITY, f64::min);
    let xs: Vec<f64> = if hi > lo {
        (0..GRID)
            .map(|i| lo + (hi - lo) * i as f64 / (GRID - 1) as f64)
            .collect()
    } else {
        vec![lo]
    };
    let points = xs
        .into_iter()
        .map(|x| {
            let ys: Vec<f64> = curves.iter().map(|c| interp(c, x)).collect();
            let (m, h) = mean_ci95(&ys);
            match spread {
                Spread::Ci95 => (x, m, m - h, m + h),
                Spread::Range => (
                    x,
                    m,
                    ys.iter().copied().fold(f64::INFINITY, f64::min),
                    ys.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                ),
            }
        })
        .collect();
    Band {
        label,
        runs: curves.len(),
        points,
    }
}

/// The `metrics.csv` columns `zoac plot --metric` draws, with their axis names.
pub const METRICS: [(&str, &str); 8] = [
    ("eval_return", "evaluation return"),
    (
        "value_bias",
        "critic bias V_w(s) - V^pi(s) (mean over evaluation states)",
    ),
    ("value_pi", "V^pi(s) (mean over evaluation states)"),
    ("train_return", "training return (perturbed policies)"),
    ("critic_loss", "critic loss"),
    ("grad_norm", "|update direction| (before the optimizer)"),
    ("theta_norm", "|theta|"),
    ("step_norm", "|step| (after the optimizer)"),
];

/// Whether a `zoac plot` argument is a CSV file (evaluation rows, as committed under
/// docs/results/) rather than a run directory.
fn is_csv(path: &Path) -> bool {
    path.extension().is_some_and(|e| e == "csv") && path.is_file()
}

/// The `(env_steps, metric)` points of a run (a run directory, or a CSV file with `env_steps`
/// and the metric's column), rows without the metric skipped.
fn metric_curve(dir: &Path, metric: &str) -> Result<Vec<(f64, f64)>> {
    let csv = is_csv(dir);
    let m = if csv {
        Metrics::load_file(dir)?
    } else {
        Metrics::load(dir)?
    };
    let (sx, sy) = (m.column(dir, "env_steps")?, m.column(dir, metric)?);
    let mut pts: Vec<(f64, f64)> = m
        .rows
        .iter()
        .filter_map(
            |r| match (r.get(sx).copied().flatten(), r.get(sy).copied().flatten()) {
                (Some(x), Some(y)) => Some((x, y)),
                _ => None,
            },
        )
        .collect();
    // Training writes finite numbers only; a hand-made CSV may not. Plotters' axis ticks loop
    // forever on a NaN, infinite or near-`f64::MAX` range, so such points are refused.
    if let Some((x, y)) = pts.iter().find(|(x, y)| !(plottable(*x) && plottable(*y))) {
        return Err(CliError::run_dir(
            dir,
            format!(
                "the point (env_steps {x:?}, {metric} {y:?}) cannot be plotted: values must be finite and within ±1e300"
            ),
        ));
    }
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    // The evaluation after the last iteration (often a run's best) is in summary.json only.
    if metric == "eval_return"
        && !csv
        && let Some(s) = rundir::load_summary(dir)?
    {
        let at = s.env_steps as f64;
        if s.final_eval_return.is_finite() && pts.last().is_none_or(|p| p.0 < at) {
            pts.push((at, s.final_eval_return));
        }
    }
    if pts.is_empty() {
        return Err(CliError::run_dir(
            dir,
            format!(
                "no `{metric}` value in metrics.csv (train longer or lower --eval-every; \
                 `value_bias` needs ZOAC with a critic and episodes that end or are long)"
            ),
        ));
    }
    Ok(pts)
}

/// `1.5M`, `250k`, `800`.
fn steps_label(x: f64) -> String {
    let a = x.abs();
    if a >= 1e6 {
        format!("{}M", trim(x / 1e6))
    } else if a >= 1e3 {
        format!("{}k", trim(x / 1e3))
    } else {
        trim(x)
    }
}

fn trim(v: f64) -> String {
    let s = format!("{v:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// The line patterns, one per round of [`COLORS`]: solid, dashed, dotted (on, off in pixels).
const DASHES: [Option<(i32, i32)>; 3] = [None, Some((8, 5)), Some((2, 4))];

fn draw_curves<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    bands: &[Band],
    title: &str,
    y_desc: &str,
) -> std::result::Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let all = bands.iter().flat_map(|b| b.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, _, lo, hi) in all {
        x0 = x0.min(x);
        x1 = x1.max(x);
        if lo.is_finite() && hi.is_finite() {
            y0 = y0.min(lo);
            y1 = y1.max(hi);
        }
    }
    x0 = x0.min(0.0);
    if x1.partial_cmp(&x0) != Some(std::cmp::Ordering::Greater) {
        x1 = x0 + 1.0;
    }
    if y1.partial_cmp(&y0) != Some(std::cmp::Ordering::Greater) {
        (y0, y1) = (y0 - 1.0, y0 + 1.0);
    }
    let pad = 0.05 * (y1 - y0);
    if ![x0, x1, y0 - pad, y1 + pad].into_iter().all(plottable) {
        return Err(format!(
            "axis ranges env steps {x0:?}..{x1:?}, {y_desc} {y0:?}..{y1:?} cannot be plotted (values must be finite and within ±1e300)"
        ));
    }
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("env steps")
        .y_desc(y_desc)
        .x_label_formatter(&|x| steps_label(*x))
        .label_style((FONT, 14))
        .draw()
        .map_err(e)?;
    for (i, b) in bands.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        if b.runs > 1 {
            let mut poly: Vec<(f64, f64)> = b.points.iter().map(|p| (p.0, p.3)).collect();
            poly.extend(b.points.iter().rev().map(|p| (p.0, p.2)));
            chart
                .draw_series(std::iter::once(Polygon::new(poly, color.mix(0.2).filled())))
                .map_err(e)?;
        }
        let label = format!("{} (n={})", b.label, b.runs);
        let style = color.stroke_width(2);
        let line = b.points.iter().map(|p| (p.0, p.1));
        // Past the palette's colours the curves repeat them with dashes, then dots, so that no
        // two of up to 3 × 8 series look alike.
        let dash = DASHES[(i / COLORS.len()) % DASHES.len()];
        let drawn = match dash {
            None => chart.draw_series(LineSeries::new(line, style)),
            Some((on, off)) => chart.draw_series(DashedLineSeries::new(line, on, off, style)),
        };
        let series = drawn.map_err(e)?.label(label);
        match dash {
            None => series.legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style)),
            Some((on, off)) => series.legend(move |(x, y)| {
                plotters::element::DashedPathElement::new(vec![(x, y), (x + 20, y)], on, off, style)
            }),
        };
        // A band of one point (a single evaluation, or runs that share one step) draws no line
        // segment: mark it, with its spread as a vertical bar when there are several runs.
        if let [(x, m, lo, hi)] = b.points[..] {
            if b.runs > 1 && lo.is_finite() && hi.is_finite() {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(x, lo), (x, hi)],
                        color.stroke_width(2),
                    )))
                    .map_err(e)?;
            }
            chart
                .draw_series(std::iter::once(Circle::new((x, m), 5, color.filled())))
                .map_err(e)?;
        }
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::LowerRight)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)
}

/// What `zoac plot` draws, besides the runs and the output file.
#[derive(Clone, Debug)]
pub struct PlotOptions {
    /// The title (default: the metric and the band).
    pub title: Option<String>,
    /// The `metrics.csv` column (see [`METRICS`]).
    pub metric: String,
    /// The shaded band.
    pub spread: Spread,
    /// Label runs by their directory name without a trailing `-seed<k>` (e.g. `N10-seed0` →
    /// `N10`) instead of `<env> <policy> <algo>`, for variants of one config (runs of one
    /// label are still one curve only when their configs agree).
    pub label_by_dir: bool,
    /// Only rows with at most this many env steps.
    pub max_steps: Option<f64>,
}

/// A run's directory name (a CSV file's name without `.csv`).
fn run_name(dir: &Path) -> String {
    if is_csv(dir) {
        dir.file_stem()
    } else {
        dir.file_name()
    }
    .map(|n| n.to_string_lossy().into_owned())
    .unwrap_or_else(|| dir.display().to_string())
}

/// A name's head and seed when it ends in `-seed<digits>`.
fn split_seed(name: &str) -> Option<(&str, u64)> {
    let (head, k) = name.rsplit_once("-seed")?;
    if k.is_empty() || !k.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    Some((head, k.parse().ok()?))
}

/// A run's label from its directory name: the name without a trailing `-seed<digits>`.
fn dir_label(dir: &Path) -> String {
    let name = run_name(dir);
    match split_seed(&name) {
        Some((head, _)) => head.to_string(),
        None => name,
    }
}

/// The settings of a run's resolved config that do not make it another experiment: the seed
/// (what varies between the trials of one curve), the budget (curves are drawn over the steps
/// all runs of a curve reached), when checkpoints are written, and the evaluation's spacing and
/// episodes (the evaluation does not feed back into training: they change where and how
/// precisely a curve is measured, not what is measured).
pub const NOT_THE_EXPERIMENT: [&str; 5] = [
    "train.seed",
    "steps",
    "checkpoint_every",
    "train.eval_every",
    "train.eval_episodes",
];

/// A run's experiment: its resolved config as JSON without [`NOT_THE_EXPERIMENT`]. Runs are
/// drawn as one curve only when their experiments are equal.
fn experiment(dir: &Path, cfg: &RunConfig) -> Result<serde_json::Value> {
    let mut v = serde_json::to_value(cfg)
        .map_err(|e| CliError::run_dir(dir, format!("cannot compare its config: {e}")))?;
    for key in NOT_THE_EXPERIMENT {
        let (parent, leaf) = key.rsplit_once('.').unwrap_or(("", key));
        let table = parent
            .split('.')
            .filter(|k| !k.is_empty())
            .try_fold(&mut v, |t, k| t.get_mut(k));
        if let Some(t) = table.and_then(serde_json::Value::as_object_mut) {
            t.remove(leaf);
        }
    }
    Ok(v)
}

/// The leaves of a JSON value by dotted key path (arrays and empty tables are leaves).
fn leaves(
    v: &serde_json::Value,
    path: &str,
    out: &mut std::collections::BTreeMap<String, serde_json::Value>,
) {
    match v.as_object() {
        Some(o) if !o.is_empty() => {
            for (k, x) in o {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                leaves(x, &p, out);
            }
        }
        _ => {
            out.insert(path.to_string(), v.clone());
        }
    }
}

/// For experiments that share a label, what sets each apart: `key=value` for every setting
/// that is not the same in all of them, a key named by the shortest end of its path that no
/// other such setting shares (`hidden` for `policy.hidden`, unless the critic's differs too).
fn settings_apart(experiments: &[&serde_json::Value]) -> Vec<String> {
    let flat: Vec<_> = experiments
        .iter()
        .map(|e| {
            let mut m = std::collections::BTreeMap::new();
            leaves(e, "", &mut m);
            m
        })
        .collect();
    let mut paths: Vec<&String> = flat.iter().flat_map(|m| m.keys()).collect();
    paths.sort();
    paths.dedup();
    paths.retain(|p| {
        flat.iter()
            .any(|m| m.get(*p) != flat.first().and_then(|f| f.get(*p)))
    });
    let names: Vec<String> = paths
        .iter()
        .map(|p| {
            let parts: Vec<&str> = p.split('.').collect();
            (1..=parts.len())
                .map(|k| parts[parts.len() - k..].join("."))
                .find(|end| {
                    paths
                        .iter()
                        .filter(|q| q.as_str() == end || q.ends_with(&format!(".{end}")))
                        .count()
                        == 1
                })
                .unwrap_or_else(|| p.to_string())
        })
        .collect();
    flat.iter()
        .map(|m| {
            names
                .iter()
                .zip(&paths)
                .map(|(name, p)| {
                    let value = match m.get(*p) {
                        None => "(absent)".to_string(),
                        Some(serde_json::Value::String(s)) => s.clone(),
                        Some(v) => v.to_string(),
                    };
                    format!("{name}={value}")
                })
                .collect::<Vec<_>>()
                .join(", ")
        })
        .collect()
}

/// The runs drawn as one curve.
struct Group {
    /// The legend label.
    label: String,
    /// The runs' experiment ([`experiment`]); `None` for CSV rows (and, with
    /// `--label-by-dir`, run directories without a config), grouped by label alone.
    experiment: Option<serde_json::Value>,
    /// Each run's seed (from its config, or a CSV's `-seed<k>` name) and path.
    runs: Vec<(Option<u64>, std::path::PathBuf)>,
    /// Each run's curve.
    curves: Vec<Curve>,
}

/// Makes the labels of groups that share one distinct: each gets what sets its experiment
/// apart from the others' (a group without a config gets `no config`). Labels that still
/// coincide (a run directory named like another's label) are numbered.
fn distinct_labels(groups: &mut [Group]) {
    let labels: Vec<String> = groups.iter().map(|g| g.label.clone()).collect();
    for (i, label) in labels.iter().enumerate() {
        let same: Vec<usize> = (0..labels.len()).filter(|&j| &labels[j] == label).collect();
        if same.len() < 2 || same.first() != Some(&i) {
            continue;
        }
        let with: Vec<usize> = same
            .iter()
            .copied()
            .filter(|&j| groups[j].experiment.is_some())
            .collect();
        let apart = settings_apart(
            &with
                .iter()
                .filter_map(|&j| groups[j].experiment.as_ref())
                .collect::<Vec<_>>(),
        );
        for &j in &same {
            let extra = match with.iter().position(|&k| k == j) {
                Some(at) => apart.get(at).cloned().unwrap_or_default(),
                None => "no config".to_string(),
            };
            if !extra.is_empty() {
                groups[j].label = format!("{label} ({extra})");
            }
        }
    }
    for j in 0..groups.len() {
        if groups[..j].iter().any(|g| g.label == groups[j].label) {
            let base = groups[j].label.clone();
            let mut n = 2;
            while groups.iter().any(|g| g.label == format!("{base} #{n}")) {
                n += 1;
            }
            groups[j].label = format!("{base} #{n}");
        }
    }
}

/// The runs' curves, grouped: runs share a curve when they share a label and their
/// experiment ([`experiment`]; CSV rows: their label alone), in the order first given, with
/// [`distinct_labels`].
///
/// # Errors
/// Unreadable runs, runs without the metric (within `--max-steps`).
fn group_runs(runs: &[std::path::PathBuf], metric: &str, opts: &PlotOptions) -> Result<Vec<Group>> {
    let mut groups: Vec<Group> = Vec::new();
    for dir in runs {
        let csv = is_csv(dir);
        let cfg = if csv || (opts.label_by_dir && !dir.join(rundir::CONFIG).is_file()) {
            None
        } else {
            Some(rundir::load_config(dir)?)
        };
        let label = match &cfg {
            Some(c) if !opts.label_by_dir => c.label(),
            _ => dir_label(dir),
        };
        let seed = match &cfg {
            Some(c) => Some(c.train.seed),
            None => split_seed(&run_name(dir)).map(|(_, k)| k),
        };
        let experiment = cfg.as_ref().map(|c| experiment(dir, c)).transpose()?;
        let mut curve = metric_curve(dir, metric)?;
        if let Some(cap) = opts.max_steps {
            curve.retain(|p| p.0 <= cap);
            if curve.is_empty() {
                return Err(CliError::run_dir(
                    dir,
                    format!("no `{metric}` value within {cap} env steps"),
                ));
            }
        }
        let run = (seed, dir.clone());
        match groups
            .iter_mut()
            .find(|g| g.label == label && g.experiment == experiment)
        {
            Some(g) => {
                g.runs.push(run);
                g.curves.push(curve);
            }
            None => groups.push(Group {
                label,
                experiment,
                runs: vec![run],
                curves: vec![curve],
            }),
        }
    }
    distinct_labels(&mut groups);
    Ok(groups)
}

/// A message for each run whose curve holds a run of the same seed before it.
fn repeated_seeds(groups: &[Group]) -> Vec<String> {
    let mut out = Vec::new();
    for g in groups {
        for (i, (seed, dir)) in g.runs.iter().enumerate() {
            if let Some(k) = seed
                && let Some((_, first)) = g.runs[..i].iter().find(|r| r.0 == Some(*k))
            {
                out.push(format!(
                    "`{}` holds seed {k} twice ({} and {}): they are one trial repeated, not \
                     independent trials, and the band understates the spread over seeds",
                    g.label,
                    first.display(),
                    dir.display()
                ));
            }
        }
    }
    out
}

/// `zoac plot RUN... --out FILE [--metric M] [--band B] [--label-by-dir] [--max-steps S]`: a
/// `metrics.csv` column (default the evaluation return; see [`METRICS`]) against env steps,
/// the mean and the band (95 % interval, or lowest to highest) over the runs of each curve:
/// the runs that share a label and their config but for [`NOT_THE_EXPERIMENT`] (CSV rows: their
/// label). Curves that would share a label get the settings that set them apart; a curve with
/// one seed twice is warned about on stderr.
///
/// # Errors
/// Unreadable runs, runs without the metric, an unknown metric, a bad output name or one in a
/// folder that does not exist, drawing failures.
pub fn plot(runs: &[std::path::PathBuf], out: &Path, opts: &PlotOptions) -> Result<()> {
    let (metric, spread) = (opts.metric.as_str(), opts.spread);
    let format = format_of(out)?;
    let Some(&(_, y_desc)) = METRICS.iter().find(|m| m.0 == metric) else {
        let known: Vec<&str> = METRICS.iter().map(|m| m.0).collect();
        return Err(CliError::invalid(
            "--metric",
            metric,
            format!("one of {}", known.join(", ")),
        ));
    };
    if runs.is_empty() {
        return Err(CliError::invalid(
            "RUN",
            "(none)",
            "give at least one run directory",
        ));
    }
    let groups = group_runs(runs, metric, opts)?;
    for warning in repeated_seeds(&groups) {
        eprintln!("warning: {warning}");
    }
    let bands: Vec<Band> = groups
        .into_iter()
        .map(|g| band(g.label, &g.curves, spread))
        .collect();
    ensure_font(out)?;
    let default_title = if metric == "eval_return" {
        format!("learning curves ({})", spread.describe())
    } else {
        format!("{metric} ({})", spread.describe())
    };
    let title = opts.title.as_deref().unwrap_or(&default_title);
    let size = (1000, 640);
    match format {
        Format::Png => draw_curves(
            BitMapBackend::new(out, size).into_drawing_area(),
            &bands,
            title,
            y_desc,
        ),
        Format::Svg => draw_curves(
            SVGBackend::new(out, size).into_drawing_area(),
            &bands,
            title,
            y_desc,
        ),
    }
    .map_err(plot_err(out))?;
    println!("wrote {}", out.display());
    Ok(())
}

/// The most trajectories `plot-policy` draws.
const MAX_TRAJECTORIES: usize = 10_000;

/// The action map and trajectories of `plot-policy`.
struct PolicyMap {
    x: (f64, f64),
    y: (f64, f64),
    cells: (usize, usize),
    /// Row-major (y outer), first action, in [-1, 1] after scaling to the bounds.
    values: Vec<f64>,
    trajectories: Vec<Vec<(f64, f64)>>,
    names: (String, String),
    title: String,
}

fn color_of(v: f64) -> RGBColor {
    // Blue (-1) through white (0) to red (+1).
    let v = v.clamp(-1.0, 1.0);
    let (r, g, b) = if v < 0.0 {
        let t = 1.0 + v;
        (t, t, 1.0)
    } else {
        let t = 1.0 - v;
        (1.0, t, t)
    };
    RGBColor((r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8)
}

fn draw_map<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    map: &PolicyMap,
) -> std::result::Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(&map.title, (FONT, 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(map.x.0..map.x.1, map.y.0..map.y.1)
        .map_err(e)?;
    let (nx, ny) = map.cells;
    let (dx, dy) = (
        (map.x.1 - map.x.0) / nx as f64,
        (map.y.1 - map.y.0) / ny as f64,
    );
    chart
        .draw_series((0..ny).flat_map(|j| {
            (0..nx).map(move |i| {
                let v = map.values.get(j * nx + i).copied().unwrap_or(0.0);
                let (x, y) = (map.x.0 + i as f64 * dx, map.y.0 + j as f64 * dy);
                Rectangle::new([(x, y), (x + dx, y + dy)], color_of(v).filled())
            })
        }))
        .map_err(e)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(map.names.0.as_str())
        .y_desc(map.names.1.as_str())
        .label_style((FONT, 14))
        .draw()
        .map_err(e)?;
    for t in &map.trajectories {
        chart
            .draw_series(LineSeries::new(t.iter().copied(), BLACK.stroke_width(2)))
            .map_err(e)?;
        if let Some(&start) = t.first() {
            chart
                .draw_series(std::iter::once(Circle::new(start, 4, BLACK.filled())))
                .map_err(e)?;
        }
    }
    root.present().map_err(e)
}

/// `zoac plot-policy RUN --out FILE`: for a task with two observations and finite observation
/// bounds (MountainCarContinuous-v0: position × velocity), the policy's first action over a
/// grid of observations (blue −max … red +max), with `trajectories` evaluation episodes drawn.
///
/// # Errors
/// A task that is not two-dimensional, unreadable runs, drawing failures.
pub fn plot_policy(dir: &Path, out: &Path, best: bool, trajectories: usize) -> Result<()> {
    // Each is kept until the picture is drawn (≈ 16 KB); more than a few thousand would hide
    // the map anyway.
    if trajectories > MAX_TRAJECTORIES {
        return Err(CliError::invalid(
            "--trajectories",
            trajectories,
            "must be at most 10000",
        ));
    }
    let format = format_of(out)?;
    let run = Loaded::new(dir, best)?;
    let mut env: Box<dyn Env> = run.task.make()?;
    let space = env.observation_space();
    let (Some(&x0), Some(&x1), Some(&y0), Some(&y1)) = (
        space.low.first(),
        space.high.first(),
        space.low.get(1),
        space.high.get(1),
    ) else {
        return Err(CliError::invalid(
            "env",
            &run.cfg.env,
            "plot-policy needs a task with two observations (MountainCarContinuous-v0)",
        ));
    };
    if env.obs_dim() != 2 || ![x0, x1, y0, y1].iter().all(|v| v.is_finite()) {
        return Err(CliError::invalid(
            "env",
            &run.cfg.env,
            "plot-policy needs a task with two bounded observations (MountainCarContinuous-v0)",
        ));
    }
    let mut policy: Box<dyn Policy> = run.saved.to_policy()?;
    let norm = &run.saved.normalizer;
    let aspace = env.action_space();
    let (lo, hi) = (
        aspace.low.first().copied().unwrap_or(-1.0),
        aspace.high.first().copied().unwrap_or(1.0),
    );
    let (mid, half) = if lo.is_finite() && hi.is_finite() && hi > lo {
        ((hi + lo) / 2.0, (hi - lo) / 2.0)
    } else {
        (0.0, 1.0)
    };
    let cells = (160usize, 120usize);
    let mut values = Vec::with_capacity(cells.0 * cells.1);
    let (mut raw, mut nobs, mut act) = ([0.0; 2], [0.0; 2], vec![0.0; env.act_dim()]);
    for j in 0..cells.1 {
        for i in 0..cells.0 {
            raw[0] = x0 + (x1 - x0) * (i as f64 + 0.5) / cells.0 as f64;
            raw[1] = y0 + (y1 - y0) * (j as f64 + 0.5) / cells.1 as f64;
            norm.normalize(&raw, &mut nobs)?;
            policy.reset();
            policy.act(&nobs, &mut act)?;
            values.push((act.first().copied().unwrap_or(0.0) - mid) / half);
        }
    }
    let seed = run.cfg.train.seed;
    let mut paths = Vec::new();
    for k in 0..trajectories as u64 {
        let mut path = Vec::new();
        env.reset(
            Some(derive_seed(seed, Stream::EvalReset, k, 0, 0)),
            &mut raw,
        )?;
        policy.reset();
        path.push((raw[0], raw[1]));
        for _ in 0..run.max_steps {
            norm.normalize(&raw, &mut nobs)?;
            policy.act(&nobs, &mut act)?;
            let st = env.step(&act, &mut raw)?;
            path.push((raw[0], raw[1]));
            if st.done() {
                break;
            }
        }
        paths.push(path);
    }
    let map = PolicyMap {
        x: (x0, x1),
        y: (y0, y1),
        cells,
        values,
        trajectories: paths,
        names: ("position".into(), "velocity".into()),
        title: format!(
            "{} {} {}: action (blue −, red +) and {trajectories} trajectories",
            run.cfg.env,
            run.cfg.policy.kind(),
            run.cfg.train.algorithm.name()
        ),
    };
    ensure_font(out)?;
    let size = (900, 700);
    match format {
        Format::Png => draw_map(BitMapBackend::new(out, size).into_drawing_area(), &map),
        Format::Svg => draw_map(SVGBackend::new(out, size).into_drawing_area(), &map),
    }
    .map_err(plot_err(out))?;
    println!("wrote {}", out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
    use super::*;

    #[test]
    fn interval_and_interpolation() {
        let (m, h) = mean_ci95(&[1.0, 2.0, 3.0]);
        assert!((m - 2.0).abs() < 1e-12);
        // sd = 1, se = 1/sqrt(3), t(2) = 4.303.
        assert!((h - 4.303 / 3f64.sqrt()).abs() < 1e-9);
        assert_eq!(mean_ci95(&[5.0]), (5.0, 0.0));
        let c = [(0.0, 0.0), (10.0, 10.0), (20.0, 0.0)];
        assert_eq!(steps_label(1_500_000.0), "1.5M");
        assert_eq!(steps_label(250_000.0), "250k");
        assert_eq!(steps_label(0.0), "0");
        assert_eq!(interp(&c, 5.0), 5.0);
        assert_eq!(interp(&c, 15.0), 5.0);
        assert_eq!(interp(&c, -1.0), 0.0);
        assert_eq!(interp(&c, 99.0), 0.0);
        let b = band(
            "x".into(),
            &[c.to_vec(), vec![(0.0, 2.0), (20.0, 2.0)]],
            Spread::Ci95,
        );
        assert_eq!(b.points.len(), GRID);
        let mid = b.points[GRID / 2];
        assert!(mid.2 <= mid.1 && mid.1 <= mid.3);
        // The range band: the two runs themselves. At x = 0 they are 0 and 2; at the grid's
        // middle (x ≈ 10) the first is ≈ 10.
        let r = band(
            "x".into(),
            &[c.to_vec(), vec![(0.0, 2.0), (20.0, 2.0)]],
            Spread::Range,
        );
        assert_eq!(r.points[0], (0.0, 1.0, 0.0, 2.0));
        let m = r.points[GRID / 2];
        assert_eq!(m.2, 2.0);
        assert!((m.3 - interp(&c, m.0)).abs() < 1e-12 && m.3 > 9.0);
        assert!(matches!(Spread::parse("ci95"), Ok(Spread::Ci95)));
        assert_eq!(dir_label(Path::new("runs/fig4/N10-seed0")), "N10");
        assert_eq!(dir_label(Path::new("a/no-gae-seed12")), "no-gae");
        assert_eq!(dir_label(Path::new("a/top-b")), "top-b");
        assert_eq!(dir_label(Path::new("a/x-seed")), "x-seed");
        assert!(Spread::parse("sd").is_err());
    }

    /// What sets configs apart is named by the shortest end of its key path that is unique
    /// among the differences; the seed, budget, checkpoints and evaluation are no difference.
    #[test]
    fn configs_are_told_apart_by_their_differing_settings() {
        let cfg = |policy: &str, critic: Vec<usize>, seed: u64| {
            let mut c = RunConfig {
                env: "InvertedPendulum-v5".into(),
                policy: policy.parse().unwrap(),
                ..RunConfig::default()
            };
            c.train.seed = seed;
            if let zoac_core::Algorithm::Zoac(z) = &mut c.train.algorithm {
                z.critic.hidden = critic;
            }
            experiment(Path::new("r"), &c).unwrap()
        };
        let a = cfg("mlp:8", vec![256, 256], 0);
        let b = cfg("mlp:32", vec![256, 256], 0);
        assert_eq!(settings_apart(&[&a, &b]), ["hidden=[8]", "hidden=[32]"]);
        let c = cfg("mlp:32", vec![64], 0);
        assert_eq!(
            settings_apart(&[&a, &b, &c]),
            [
                "policy.hidden=[8], critic.hidden=[256,256]",
                "policy.hidden=[32], critic.hidden=[256,256]",
                "policy.hidden=[32], critic.hidden=[64]"
            ]
        );
        let mut other = RunConfig {
            env: "InvertedPendulum-v5".into(),
            policy: "mlp:8".parse().unwrap(),
            steps: 77,
            checkpoint_every: 3,
            ..RunConfig::default()
        };
        other.train.seed = 9;
        other.train.eval_every = 1;
        other.train.eval_episodes = 2;
        assert_eq!(experiment(Path::new("r"), &other).unwrap(), a);
        other.train.noise_table_size += 1;
        assert_eq!(
            settings_apart(&[&a, &experiment(Path::new("r"), &other).unwrap()]),
            ["noise_table_size=25000000", "noise_table_size=25000001"]
        );
    }

    #[test]
    fn labels_that_coincide_are_made_distinct() {
        let group = |label: &str, experiment: Option<serde_json::Value>| Group {
            label: label.into(),
            experiment,
            runs: Vec::new(),
            curves: Vec::new(),
        };
        let mut groups = vec![
            group("x", Some(serde_json::json!({"a": 1, "b": "tanh"}))),
            group("x", None),
            group("x", Some(serde_json::json!({"a": 1, "b": "relu"}))),
            group("x (b=relu)", None),
            group("y", None),
        ];
        distinct_labels(&mut groups);
        let labels: Vec<&str> = groups.iter().map(|g| g.label.as_str()).collect();
        assert_eq!(
            labels,
            [
                "x (b=tanh)",
                "x (no config)",
                "x (b=relu)",
                "x (b=relu) #2",
                "y"
            ]
        );
    }

    #[test]
    fn curves_past_the_palette_are_dashed_then_dotted() {
        // 17 series: the 1st, 9th and 17th share the first colour and must differ in pattern.
        let bands: Vec<Band> = (0..17)
            .map(|i| Band {
                label: format!("s{i}"),
                runs: 1,
                points: (0..50)
                    .map(|k| (k as f64 * 10.0, i as f64 + k as f64, 0.0, 0.0))
                    .collect(),
            })
            .collect();
        ensure_font(Path::new("t.svg")).unwrap();
        let mut svg = String::new();
        draw_curves(
            SVGBackend::with_string(&mut svg, (800, 500)).into_drawing_area(),
            &bands,
            "t",
            "y",
        )
        .unwrap();
        // Each line segment in the first colour is one SVG element naming that colour.
        let c = COLORS[0];
        let hex = format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2);
        let first = svg.matches(&hex).count();
        // A solid curve and its legend line are 2 elements; the dashed and dotted curves of 49
        // segments over 490 units are many more.
        assert!(first > 20, "{first} elements in {hex}");
        // Every series has its legend entry.
        for i in 0..17 {
            assert!(svg.contains(&format!("\ns{i} (n=1)\n")), "legend of s{i}");
        }
    }

    #[test]
    fn a_single_evaluation_is_marked() {
        let draw = |bands: &[Band]| {
            ensure_font(Path::new("t.svg")).unwrap();
            let mut svg = String::new();
            draw_curves(
                SVGBackend::with_string(&mut svg, (800, 500)).into_drawing_area(),
                bands,
                "t",
                "y",
            )
            .unwrap();
            svg
        };
        let one = |runs, points: Vec<(f64, f64, f64, f64)>| Band {
            label: "x".into(),
            runs,
            points,
        };
        // One run, one point: a marker and no bar.
        let svg = draw(&[one(1, vec![(20_000.0, 135.7, 135.7, 135.7)])]);
        assert_eq!(svg.matches("<circle").count(), 1, "{svg}");
        // Three runs at one step: the marker and its interval as a bar (one more line in the
        // series' colour; the grid lines differ with the axis range).
        let c = COLORS[0];
        let hex = format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2);
        let bars = |svg: &str| {
            svg.lines()
                .filter(|l| l.contains("<polyline") && l.contains(&hex))
                .count()
        };
        let with_bar = draw(&[one(3, vec![(20_000.0, 135.7, 120.0, 150.0)])]);
        assert_eq!(with_bar.matches("<circle").count(), 1);
        assert_eq!(bars(&with_bar), bars(&svg) + 1);
        // A curve of several points has no markers.
        let curve = draw(&[one(1, vec![(0.0, 1.0, 1.0, 1.0), (10.0, 2.0, 2.0, 2.0)])]);
        assert_eq!(curve.matches("<circle").count(), 0);
    }

    #[test]
    fn the_final_evaluation_ends_the_return_curve() {
        let dir = std::env::temp_dir().join(format!("zoac-cli-final-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(
            dir.join(rundir::METRICS),
            format!(
                "{}\n1,10,0.1,5,7.5,,0,1,,\n2,20,0.2,6,,,0,1,,\n",
                rundir::METRICS_HEADER
            ),
        )
        .unwrap();
        // No summary yet (a run in progress): the rows alone.
        assert_eq!(
            metric_curve(&dir, "eval_return").unwrap(),
            vec![(10.0, 7.5)]
        );
        let summary = rundir::Summary {
            env: "Pendulum-v1".into(),
            policy: "linear".into(),
            algorithm: "zoac".into(),
            seed: 0,
            completed: true,
            stop_reason: "MaxEnvSteps".into(),
            iterations: 2,
            env_steps: 20,
            wall_time_s: 0.2,
            steps_per_s: 100.0,
            best_eval_return: Some(9.0),
            best_iteration: Some(2),
            best_env_steps: Some(20),
            final_eval_return: 9.0,
            eval_episodes: 10,
            ranks: 1,
            comm_bytes_per_iteration: 0.0,
            comm_s_per_iteration: 0.0,
            versions: rundir::Versions::current(),
        };
        std::fs::write(
            dir.join(rundir::SUMMARY),
            serde_json::to_vec(&summary).unwrap(),
        )
        .unwrap();
        assert_eq!(
            metric_curve(&dir, "eval_return").unwrap(),
            vec![(10.0, 7.5), (20.0, 9.0)]
        );
        // Other columns are the rows only.
        assert_eq!(
            metric_curve(&dir, "train_return").unwrap(),
            vec![(10.0, 5.0), (20.0, 6.0)]
        );
        // A last row evaluated already is not drawn twice.
        std::fs::write(
            dir.join(rundir::METRICS),
            format!(
                "{}\n1,10,0.1,5,7.5,,0,1,,\n2,20,0.2,6,9,,0,1,,\n",
                rundir::METRICS_HEADER
            ),
        )
        .unwrap();
        assert_eq!(metric_curve(&dir, "eval_return").unwrap().len(), 2);
        // A CSV of evaluation rows in place of a run directory: its rows, its name for a label.
        let rows = dir.join("ars-hopper-seed3.csv");
        std::fs::write(
            &rows,
            "iteration,env_steps,wall_time_s,eval_return\n1,10,0.1,7.5\n2,20,0.2,9\n",
        )
        .unwrap();
        assert_eq!(
            metric_curve(&rows, "eval_return").unwrap(),
            vec![(10.0, 7.5), (20.0, 9.0)]
        );
        assert_eq!(dir_label(&rows), "ars-hopper");
        assert!(metric_curve(&rows, "value_bias").is_err());
        std::fs::remove_dir_all(&dir).ok();
    }
}
