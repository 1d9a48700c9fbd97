//! The `bumpsweep` command line: parses and validates, then hands over to the library.

use bumpsweep::sweep::run::{self as runner, RunOptions};
use bumpsweep::sweep::{limit, limit_progress, status, Sweep, Validation};
use bumpsweep::{io, run_scenario, Error, InputError, Scenario, Summary};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// mimalloc instead of glibc's malloc: the solver's set-up of a contact
/// configuration allocates its matrices, and glibc's free lists made a
/// fresh scenario measurably slower (docs/dev/perf-log.md); by its plain
/// entry points where they align enough (`bumpsweep::allocator`).
#[global_allocator]
static GLOBAL: bumpsweep::allocator::Allocator = bumpsweep::allocator::Allocator;

#[derive(Parser)]
#[command(
    name = "bumpsweep",
    version,
    about = "Vehicle bump test of small and medium span bridges: simulate and sweep"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate one scenario: static → wheel falling → touchdown → coupled free decay.
    Simulate {
        /// Scenario file (TOML), or a sweep file: its base scenario, without [sweep] and [limit].
        scenario: PathBuf,
        /// Print the summary as one JSON object on stdout.
        #[arg(long)]
        json: bool,
        /// Write the time history to FILE (Parquet, or CSV when FILE ends in .csv).
        #[arg(long, value_name = "FILE")]
        history: Option<PathBuf>,
        /// Treat plausibility warnings (likely unit slips) as errors (exit 2).
        #[arg(long)]
        strict: bool,
    },
    /// Show a sweep's axes, scenario count and estimated run time, without running it.
    Plan {
        /// Sweep file (TOML).
        sweep: PathBuf,
        /// Threads assumed for the estimate (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Run a sweep: every scenario of the plan, results streamed to DIR/summary/ as Parquet.
    Run {
        /// Sweep file (TOML).
        sweep: PathBuf,
        /// Output directory.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Run shard K of N (1-based); also read from SLURM_ARRAY_TASK_ID/COUNT.
        #[arg(long, value_name = "K/N")]
        shard: Option<String>,
        /// Keep finished parts of an interrupted run and do the rest.
        #[arg(long)]
        resume: bool,
        /// Discard this shard's earlier results in DIR.
        #[arg(long, conflicts_with = "resume")]
        force: bool,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Also write time histories to DIR/histories/ (long format).
        #[arg(long)]
        histories: bool,
        /// Re-diagonalise for every scenario (benchmark of the reuse; same results).
        #[arg(long, hide = true)]
        no_reuse: bool,
        /// Scenarios per Parquet part (default 65536, or 64 with --histories).
        #[arg(long, hide = true)]
        part_rows: Option<u64>,
        /// No progress output.
        #[arg(long, short)]
        quiet: bool,
        /// Treat plausibility warnings (likely unit slips) as errors (exit 2), checked before anything runs.
        #[arg(long)]
        strict: bool,
    },
    /// Plot as SVG or PNG: a history file (moment against time, stages shaded) or a sweep's results
    /// (peak moment against obstacle height, one line per configuration).
    Plot {
        /// A history (.parquet or .csv from `simulate --history`) or a `run` output directory.
        source: PathBuf,
        /// The file to write: PNG when it ends in .png, else SVG.
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
        /// Column on the x axis (default t_s for a history, bump_height_m for a sweep).
        #[arg(long)]
        x: Option<String>,
        /// Column on the y axis (default moment_Nm for a history, peak_moment_Nm for a sweep).
        #[arg(long)]
        y: Option<String>,
        /// One line per value of this column (sweeps; default: the first swept parameter that varies).
        #[arg(long)]
        by: Option<String>,
    },
    /// One self-contained HTML report of a run and/or limit directory: what was run, the
    /// height-selection table, peak moment against height, the limit map, histories.
    Report {
        /// A `run` and/or `limit` output directory.
        dir: PathBuf,
        /// The HTML file to write (default DIR/report.html).
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
        /// One panel per value of this swept parameter (default: the first swept one).
        #[arg(long)]
        by: Option<String>,
    },
    /// What a run directory holds: per shard complete / interrupted / running / missing, scenarios done
    /// and expected, failures by kind, whether the dataset is complete, and the commands that finish it.
    Status {
        /// A `run` (or `limit`) output directory.
        dir: PathBuf,
        /// Print one JSON object (top-level boolean `complete`, per-shard details) instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Which uncertain parameter drives each output: first-order and total Sobol' indices of a
    /// `design = "saltelli"` run's summary outputs, per configuration and height; writes
    /// DIR/sensitivity.parquet.
    Sensitivity {
        /// A `run` output directory of a sampled sweep with `design = "saltelli"`.
        dir: PathBuf,
    },
    /// Find the limit (and minimum useful) obstacle height of every configuration; writes DIR/limits.parquet.
    Limit {
        /// Sweep file (TOML) with a [limit] table.
        sweep: PathBuf,
        /// Output directory.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Keep the configurations an interrupted search finished (DIR/.limits-progress) and do the rest.
        #[arg(long)]
        resume: bool,
        /// Discard an earlier search in DIR (its checkpoint and limits.parquet).
        #[arg(long, conflicts_with = "resume")]
        force: bool,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Treat plausibility warnings (likely unit slips) as errors (exit 2), checked before anything runs.
        #[arg(long)]
        strict: bool,
    },
}

/// How a command failed: bad input or I/O (exit 2 or 1), or some scenarios of a sweep (exit 3).
enum Failure {
    Other(Error),
    Failed(u64),
    /// Stopped by SIGTERM/SIGINT with the solved work kept (exit 75).
    Interrupted,
}
use Failure::{Failed, Interrupted, Other};

/// SIGTERM (a scheduler's time limit, `scancel`) and SIGINT (Ctrl-C) ask the
/// runner to stop; a second one of either kills at once. SIGXFSZ is caught
/// (and nothing done) so that a file-size limit is a write error naming the
/// file, not a silent death.
fn install_stop_handlers() {
    #[cfg(unix)]
    {
        use signal_hook::consts::{SIGINT, SIGTERM, SIGXFSZ};
        use signal_hook::flag;
        let stop = runner::stop_flag();
        for sig in [SIGTERM, SIGINT] {
            // Registered first, so it sees the flag as it was before this
            // signal: the default action (death) once a stop was asked.
            let _ = flag::register_conditional_default(sig, stop);
            let _ = flag::register(sig, stop);
        }
        let _ = flag::register(SIGXFSZ, std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false)));
    }
}

impl From<Error> for Failure {
    fn from(e: Error) -> Self {
        Other(e)
    }
}

impl From<InputError> for Failure {
    fn from(e: InputError) -> Self {
        Other(e.into())
    }
}

fn main() -> ExitCode {
    // Die quietly when the reader of our output goes away (`... | head`), as
    // Unix tools do: SIGPIPE's default action, which Rust's start-up replaced.
    #[cfg(unix)]
    let _ = signal_hook::flag::register_conditional_default(
        signal_hook::consts::SIGPIPE,
        std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true)),
    );
    let cli = Cli::parse();
    let res = match cli.command {
        Command::Simulate { scenario, json, history, strict } => simulate(&scenario, json, history.as_deref(), strict),
        Command::Plan { sweep, threads } => plan(&sweep, threads),
        Command::Run { sweep, out, shard, resume, force, threads, histories, no_reuse, part_rows, quiet, strict } => {
            run(
                &sweep,
                RunOptions { out, shard: None, resume, force, threads, histories, no_reuse, quiet, part_rows },
                shard.as_deref(),
                strict,
            )
        }
        Command::Limit { sweep, out, resume, force, threads, strict } => {
            limits(&sweep, &out, threads, strict, limit_progress::Mode { resume, force })
        }
        Command::Report { dir, out, by } => report(&dir, out, by.as_deref()),
        Command::Status { dir, json } => status(&dir, json),
        Command::Sensitivity { dir } => sensitivity(&dir),
        Command::Plot { source, out, x, y, by } => plot(&source, &out, x.as_deref(), y.as_deref(), by.as_deref()),
    };
    match res {
        Ok(()) => ExitCode::SUCCESS,
        Err(Interrupted) => ExitCode::from(runner::EXIT_INTERRUPTED),
        Err(Failed(n)) => {
            eprintln!("error: {n} scenario(s) failed (their rows carry the message in `status`)");
            ExitCode::from(3)
        }
        Err(Other(e)) => {
            eprintln!("error: {e}");
            ExitCode::from(match e {
                Error::Input(_) => 2,
                _ => 1,
            })
        }
    }
}

fn simulate(
    path: &std::path::Path,
    json: bool,
    history: Option<&std::path::Path>,
    strict: bool,
) -> Result<(), Failure> {
    let name = path.display().to_string();
    let sc = read_scenario(path)?;
    // The checks need only the statics: they run (and `--strict` refuses)
    // before the solve, and are printed even when the solve then fails.
    let checks = scenario_warnings(&sc);
    if strict {
        if let Some(w) = checks.first() {
            return Err(InputError::new(&name, &w.key, format!("{} (--strict)", w.message)).into());
        }
    }
    for w in &checks {
        eprintln!("warning: {name}: {w}");
    }
    let (model, resp) = run_scenario(&sc, &name, history.is_some())?;
    let summary = Summary::new(&sc, &model, &resp);
    if let (Some(p), Some(h)) = (history, resp.history.as_ref()) {
        let provenance = [
            ("bumpsweep_version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
            ("scenario_file".to_string(), name.clone()),
        ];
        io::history::write(p, &model, h, &provenance)?;
    }
    if json {
        println!("{}", serde_json::to_string(&summary).expect("summary serialises"));
    } else {
        print_human(&name, &sc, &model, &summary, &resp);
        if sc.is_space() {
            print_space(&sc, &summary);
        }
        if let Some(p) = history {
            println!("history     {} ({} samples)", p.display(), resp.history.as_ref().map_or(0, |h| h.t.len()));
        }
    }
    for w in &resp.warnings {
        eprintln!("warning: {w}");
    }
    Ok(())
}

/// The tables of a sweep file that `simulate` leaves out.
const SWEEP_ONLY: [&str; 3] = ["sweep", "limit", "sample"];

/// The scenario `simulate` solves: the file itself, or a sweep file's base
/// scenario (the file less `[sweep]` and `[limit]`, validated whole, so an
/// unknown key anywhere is still an error), saying on stderr which tables
/// were left out.
fn read_scenario(path: &std::path::Path) -> Result<Scenario, InputError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| InputError::new(&name, "", format!("cannot read: {e}")))?;
    let ignored: Vec<&str> = match text.parse::<toml::Table>() {
        Ok(t) => SWEEP_ONLY.into_iter().filter(|k| t.contains_key(*k)).collect(),
        Err(_) => Vec::new(), // the scenario reader says where the TOML is broken
    };
    if ignored.is_empty() {
        return Scenario::from_toml_str(&text, &name);
    }
    let sweep = Sweep::from_toml_str(&text, &name)?;
    let tables: Vec<String> = ignored
        .iter()
        .map(|t| match *t {
            "sweep" if !sweep.axes.is_empty() => {
                let axes: Vec<String> = sweep
                    .axes
                    .iter()
                    .map(|a| match a.keys.len() {
                        1 => a.keys[0].clone(),
                        n => format!("{} zipped with {} more", a.keys[0], n - 1),
                    })
                    .collect();
                format!("[sweep] ({} scenarios: {})", sweep.len(), axes.join(" × "))
            }
            other => format!("[{other}]"),
        })
        .collect();
    eprintln!(
        "note: {name} is a sweep file: simulating its base scenario (bump.height = {} m); ignored: {} \
         (for `bumpsweep run` and `bumpsweep limit`)",
        sweep.base_scenario.bump.height,
        tables.join(" and ")
    );
    Ok(sweep.base_scenario)
}

/// The plausibility warnings of one scenario, from its final static state.
fn scenario_warnings(sc: &Scenario) -> Vec<bumpsweep::checks::Warning> {
    let Ok(model) = bumpsweep::Model::build(sc) else {
        return Vec::new();
    };
    let Ok((u, tires)) = bumpsweep::solver::final_static(&model) else {
        return Vec::new();
    };
    let st = bumpsweep::checks::Statics {
        deflection: model.deflection(&u),
        moment: model.static_moment(&u, &tires),
        tire_forces: &tires,
    };
    bumpsweep::checks::plausibility(sc, &model, &st)
}

/// The plausibility warnings of a sweep, checked on the first and last
/// scenario of every configuration (the height axis is innermost), each
/// distinct message once with how many configurations it concerns.
///
/// Read with [`Validation::SamplesLater`], it is also the validation of
/// every sample (the first scenario of the groups `sample_of_group`
/// names: a failure there is the input error `Validation::Every` reports)
/// and then of the heights: each sample's scenario is built here once,
/// not once more for the validation (~43 k instructions each, 2.6 % of a
/// fresh T-beam sample). With `keep` (`run`) each group's first scenario
/// is also kept for the solve ([`Sweep::keep_first_scenario`]).
fn sweep_warnings(sweep: &Sweep, keep: bool) -> Result<Vec<(bumpsweep::checks::Warning, u64)>, InputError> {
    use rayon::prelude::*;
    // Each group's warnings (deduplicated within it), built in parallel: a
    // sampled sweep builds a model per sample here, which on 2 threads was
    // a third of a fresh run's time serially. Merged in group order, so
    // the list and its counts are those of a serial pass.
    let per_group = |g: u64| -> Result<Vec<bumpsweep::checks::Warning>, InputError> {
        // A million-scenario sweep takes seconds here: a stop request ends it (the caller then stops).
        if runner::stop_requested() {
            return Ok(Vec::new());
        }
        let (first, last) = (g * sweep.group_len(), (g + 1) * sweep.group_len() - 1);
        // A group of one height (every sample of a sampled sweep) is built once, not twice.
        let ids = if first == last { vec![first] } else { vec![first, last] };
        let mut here: Vec<bumpsweep::checks::Warning> = Vec::new();
        for id in ids {
            let sc = match sweep.scenario(id) {
                Ok(sc) => sc,
                Err(e) => match sweep.sample_of_group(g) {
                    Some(i) if id == first => return Err(sweep.sample_error(i, e)),
                    _ => continue,
                },
            };
            for w in scenario_warnings(&sc) {
                if !here.iter().any(|h| h.key == w.key) {
                    here.push(w);
                }
            }
            if keep && id == first {
                sweep.keep_first_scenario(g, sc);
            }
        }
        Ok(here)
    };
    let mut out: Vec<(bumpsweep::checks::Warning, u64)> = Vec::new();
    // In chunks, so that a million groups never hold a million lists.
    const CHUNK: u64 = 4096;
    let groups = sweep.groups();
    let mut start = 0;
    while start < groups && !runner::stop_requested() {
        let end = (start + CHUNK).min(groups);
        let lists: Vec<Result<Vec<bumpsweep::checks::Warning>, InputError>> =
            (start..end).into_par_iter().map(per_group).collect();
        // The first failing sample in plan order, as the validation reports it.
        for w in lists {
            for w in w? {
                match out.iter_mut().find(|(o, _)| o.key == w.key) {
                    Some((_, n)) => *n += 1,
                    None => out.push((w, 1)),
                }
            }
        }
        start = end;
    }
    if !runner::stop_requested() {
        sweep.validate_after_samples()?;
    }
    Ok(out)
}

/// Stops before anything is written when a stop was requested during the
/// set-up of `run` or `limit` (reading and checking a large sweep takes seconds).
fn stopped_in_setup() -> Result<(), Failure> {
    if runner::stop_requested() {
        eprintln!("interrupted during the set-up: nothing written; run the same command again");
        return Err(Interrupted);
    }
    Ok(())
}

/// Prints a sweep's plausibility warnings, or fails on the first with `strict`.
fn check_sweep(sweep: &Sweep, strict: bool, keep: bool) -> Result<(), Failure> {
    let ws = sweep_warnings(sweep, keep);
    // Cut short by a stop: neither print nor judge a partial list.
    stopped_in_setup()?;
    let ws = ws?;
    if strict {
        if let Some((w, n)) = ws.first() {
            return Err(InputError::new(
                &sweep.file,
                &w.key,
                format!("{} ({n} configuration(s); --strict)", w.message),
            )
            .into());
        }
    }
    for (w, n) in &ws {
        eprintln!("warning: {}: {w} ({n} configuration(s))", sweep.file);
    }
    Ok(())
}

fn print_human(name: &str, sc: &Scenario, model: &bumpsweep::Model, s: &Summary, r: &bumpsweep::Response) {
    let axles: Vec<String> = sc.bump.axles.iter().map(|k| (k + 1).to_string()).collect();
    println!("bumpsweep simulate  {name}");
    println!(
        "model       {} modes, {} integrator, {} contact, {} moment",
        s.modes, s.method, s.contact, s.moment_method
    );
    println!(
        "bridge      span {:.3} m, f1 = {:.3} Hz empty, {:.3} Hz with the vehicle on it",
        s.span_m,
        s.f1_bridge_hz,
        s.f1_coupled_hz.unwrap_or(f64::NAN)
    );
    if sc.is_space() {
        println!(
            "deck        {} members in {} harmonics ({} deck modes), girder {} reported below (eta_static = {:.4}), section x = {:.3} m",
            sc.deck.positions.len(),
            sc.bridge.modes,
            model.n_modes,
            s.girder,
            s.eta,
            sc.output.x
        );
    } else {
        println!("girder      {} (eta = {:.4}), section x = {:.3} m", s.girder, s.eta, sc.output.x);
    }
    println!(
        "bump        h = {:.4} m under axle(s) {}, vehicle {:.0} kg at lateral {:.3} m",
        s.bump_height_m,
        axles.join(","),
        s.body_mass_kg,
        s.lateral_m
    );
    print_truck(sc, model, s, r);
    println!();
    println!("Stage I     static moment {:>12.3} kN·m  (obstacle in place)", s.stage1_moment_nm / 1e3);
    if let bumpsweep::scenario::Release::RollOff(law) = sc.bump.release {
        println!(
            "release     roll-off at {} m/s over the edge (wheel radius {} m): the support reaches the deck at t_e = {:.6} s",
            law.speed, law.tire_radius, s.release_end_s
        );
    }
    if s.t_touchdown_s > s.release_end_s {
        println!("Stage II    wheel falls; touchdown at t = {:.6} s", s.t_touchdown_s);
    } else if s.release_end_s > 0.0 {
        println!("Stage II    none: the tire follows the arc down to the deck; touchdown at t_e");
    } else {
        println!("Stage II    none: the obstacle is lower than the static tire compression");
    }
    if !r.contact_log.is_empty() {
        let shown: Vec<String> = r
            .contact_log
            .iter()
            .take(8)
            .map(|e| {
                format!("{} {} at {:.5} s", model.tires[e.tire].name(), if e.landing { "lands" } else { "leaves" }, e.t)
            })
            .collect();
        let more = r.contact_log.len().saturating_sub(8);
        println!(
            "contact     {}{}",
            shown.join(", "),
            if more > 0 { format!(" (+{more} more)") } else { String::new() }
        );
    }
    println!("Stage III   coupled free decay to t = {:.3} s", r.t_followed);
    println!();
    println!("peak moment     {:>12.3} kN·m  at t = {:.5} s", s.peak_moment_nm / 1e3, s.t_peak_moment_s);
    println!("min moment      {:>12.3} kN·m  at t = {:.5} s", s.min_moment_nm / 1e3, s.t_min_moment_s);
    println!("static moment   {:>12.3} kN·m  (vehicle at rest, no obstacle)", s.static_moment_nm / 1e3);
    println!("DAF             {:>12.4}       (impact coefficient {:.4})", s.daf, s.impact_coefficient);
    println!(
        "dead load       {:>12.3} kN·m  ({}); dead + peak {:.3} kN·m",
        s.dead_load_moment_nm / 1e3,
        if sc.bridge.dead_load_moment.is_some() {
            "bridge.dead_load_moment".to_string()
        } else {
            format!("self-weight + {:.0} N/m superimposed", sc.bridge.superimposed_dead_load)
        },
        s.total_peak_moment_nm / 1e3
    );
    if let Some(d) = model.bridge.design_moment(sc.deck.girder) {
        println!(
            "design moment   {:>12.3} kN·m  (vehicle moment alone uses {:.1} % of it; dead + vehicle uses {:.1} %)",
            d / 1e3,
            100.0 * s.peak_moment_nm / d,
            100.0 * s.total_peak_moment_nm / d
        );
    }
    println!(
        "decay signal    {:>12.3} kN·m  (largest moment excursion from the final static value after touchdown{})",
        s.decay_moment_amplitude_nm / 1e3,
        s.decay_strain_amplitude.map_or(String::new(), |e| format!("; {:.2} µε", e * 1e6))
    );
    match (s.bridge_mode_moment_amplitude_nm, s.bridge_mode_hz) {
        (Some(a), Some(f)) => println!(
            "bridge mode     {:>12.3} kN·m  ({f:.3} Hz pair's amplitude at touchdown{})",
            a / 1e3,
            s.bridge_mode_strain_amplitude.map_or(String::new(), |e| format!("; {:.2} µε", e * 1e6))
        ),
        _ => println!("bridge mode     (no girder-dominated pair in the contact set at touchdown)"),
    }
    match s.peak_strain {
        Some(e) => println!("peak strain     {:>12.3} µε", e * 1e6),
        None => println!("peak strain     (give bridge.y_bottom)"),
    }
    println!("peak deflection {:>12.4} mm    at t = {:.5} s", s.peak_deflection_m * 1e3, s.t_peak_deflection_s);
    println!(
        "peak accel      {:>12.4} m/s²  at t = {:.5} s (modes ≤ {} Hz)",
        s.peak_accel_m_s2, s.t_peak_accel_s, sc.output.accel_cutoff_hz
    );
    let peak_tire = model.tire_of_output(r.peak_tire_force.source).map(|k| &model.tires[k]);
    println!(
        "peak tire force {:>12.3} kN    {} at t = {:.5} s",
        s.peak_tire_force_n / 1e3,
        peak_tire.map_or(format!("axle {}", s.peak_tire_force_axle), |t| t.name()),
        s.t_peak_tire_force_s
    );
    if let Some(roll) = s.peak_roll_rad {
        println!("peak body roll  {:>12.5} rad   ({:.3}°)", roll, roll.to_degrees());
    }
    match s.min_tire_force_n {
        Some(f) => println!("min tire force  {:>12.3} kN    ({} lift-off(s))", f / 1e3, s.liftoffs),
        None => println!("min tire force  (no landing maximum before t_end)"),
    }
}

/// The truck as an engineer knows it: gross mass, static axle loads (given
/// beside achieved), and which axles stand off the span.
fn print_truck(sc: &Scenario, model: &bumpsweep::Model, s: &Summary, r: &bumpsweep::Response) {
    let loads: Vec<String> = s.static_axle_loads_n.iter().map(|p| format!("{:.1}", p / 1e3)).collect();
    println!(
        "truck       gross {:.0} kg ({:.1} kN), {} axles; static axle loads on rigid ground {} kN",
        s.gross_mass_kg,
        s.gross_mass_kg * bumpsweep::scenario::STANDARD_GRAVITY / 1e3,
        sc.vehicle.axles.len(),
        loads.join(" / ")
    );
    if let Some(g) = &sc.vehicle.given_axle_loads {
        let given: Vec<String> = g.iter().map(|p| format!("{:.1}", p / 1e3)).collect();
        let worst = g.iter().zip(&s.static_axle_loads_n).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        println!(
            "            given {} kN (largest difference {:.2} kN); body {:.0} kg with its CG where the given loads balance",
            given.join(" / "),
            worst / 1e3,
            sc.vehicle.body_mass
        );
        if g.len() >= 3 {
            println!(
                "            {} axles on a rigid body are statically indeterminate: the split follows each axle's \
                 suspension and tire stiffness in series, so it can differ from the weighbridge's",
                g.len()
            );
        }
    }
    let deck: Vec<String> = r.static_tire_forces.iter().map(|p| format!("{:.1}", p / 1e3)).collect();
    let per = if model.tires.iter().any(|t| t.side != 0) { " (left / right per axle)" } else { "" };
    println!("            tire forces at rest on the deck{per} {} kN", deck.join(" / "));
    // Stage I: the obstacle lifts the bumped axle(s) and shifts load between
    // the axles (from three axles on, or across the wheel lines).
    let stage1: Vec<String> = r.stage1_tire_forces.iter().map(|p| format!("{:.1}", p / 1e3)).collect();
    let shift: Vec<f64> = r.stage1_tire_forces.iter().zip(&r.static_tire_forces).map(|(a, b)| (a - b) / 1e3).collect();
    let bumped: Vec<String> = sc.bump.axles.iter().map(|k| (k + 1).to_string()).collect();
    let wheel = match (sc.is_space(), sc.bump.sides) {
        (true, bumpsweep::scenario::Sides::Left) => "'s left wheel",
        (true, bumpsweep::scenario::Sides::Right) => "'s right wheel",
        _ => "",
    };
    println!(
        "            tire forces with axle {}{wheel} on the obstacle (Stage I){per} {} kN{}",
        bumped.join(", "),
        stage1.join(" / "),
        if shift.iter().all(|d| d.abs() < 0.05) {
            ", as at rest".to_string()
        } else {
            let d: Vec<String> =
                shift.iter().map(|d| if d.abs() < 0.05 { "0.0".into() } else { format!("{d:+.1}") }).collect();
            format!(" ({} kN against at rest: the obstacle shifts load between the tires)", d.join(" / "))
        }
    );
    let xs = sc.axle_positions();
    let off: Vec<String> = xs
        .iter()
        .enumerate()
        .filter(|(_, x)| **x <= 0.0 || **x >= sc.bridge.span)
        .map(|(k, x)| format!("axle {} at x = {x:.2} m", k + 1))
        .collect();
    if !off.is_empty() {
        println!("            off the span, on rigid ground: {}", off.join(", "));
    }
}

/// What the space model changes: every girder's peaks, the governing
/// girder, and the static share against the section-6 methods (with the
/// single-girder answer of the one an engineer would pick for this deck).
fn print_space(sc: &Scenario, s: &Summary) {
    use bumpsweep::model::distribution;
    use bumpsweep::scenario::{BridgeSpec, Connection, VehicleSpec};
    let BridgeSpec::Deck(d) = &sc.bridge_model else { return };
    println!();
    println!("every girder at x = {:.3} m (the space model)", sc.output.x);
    println!(
        "  girder  peak kN·m   at s      min kN·m  static kN·m    DAF   eta_static  utilisation  peak defl mm  peak accel m/s²"
    );
    for g in &s.girders {
        println!(
            "  {:>6}  {:>9.1}  {:>7.4}  {:>9.1}  {:>11.1}  {:>6.3}  {:>10.4}  {:>11}  {:>12.3}  {:>15.3}{}",
            g.girder,
            g.peak_moment_nm / 1e3,
            g.t_peak_moment_s,
            g.min_moment_nm / 1e3,
            g.static_moment_nm / 1e3,
            g.daf,
            g.eta_static,
            g.moment_utilisation.map_or("—".into(), |u| format!("{:.1} %", 100.0 * u)),
            g.peak_deflection_m * 1e3,
            g.peak_accel_m_s2,
            if Some(g.girder) == s.governing_girder { "  ← governing" } else { "" }
        );
    }
    // The coefficients of docs/model.md#distribution (§6) for the same deck and wheel lines.
    let e = sc.bump.lateral;
    let methods = distribution::textbook_methods(&d.ei, &d.gj, &sc.deck.positions, sc.bridge.span);
    let pick = match d.connection {
        Connection::Hinge => "hinged-plate",
        Connection::Slab { .. } | Connection::Rigid => "eccentric-compression-torsion",
    };
    println!();
    println!(
        "governing   girder {} ({}){}",
        s.governing_girder.unwrap_or(0),
        s.governing_peak_moment_nm.map_or(String::new(), |m| format!("peak {:.1} kN·m", m / 1e3)),
        s.governing_utilisation.map_or(String::new(), |u| format!(", {:.1} % of its design moment", 100.0 * u))
    );
    println!(
        "eta_static  {:.4} for girder {} (its final static moment over the sum of all girders'); section 6 gives:",
        s.eta_static.unwrap_or(f64::NAN),
        s.girder
    );
    for (name, m) in &methods {
        let eta = distribution::coefficient(m, &sc.deck.positions, sc.deck.girder, e, sc.vehicle.track);
        println!(
            "            {name:<30} η = {eta:.4}{}",
            if *name == pick { "  (the usual choice for this deck)" } else { "" }
        );
    }
    // The single-girder model with the usual method, beside the deck's answer.
    if let Some((_, m)) = methods.iter().find(|(n, _)| *n == pick) {
        let mut one = sc.clone();
        let j = sc.deck.girder;
        one.bridge_model = BridgeSpec::Girder(m.clone());
        one.vehicle_model = VehicleSpec::HalfCar;
        one.bridge.ei = d.ei[j];
        one.bridge.mass_per_length = d.mass[j];
        one.bridge.y_bottom = d.y_bottom[j];
        one.bridge.design_moment = d.design_moment[j];
        one.bridge.max_frequency_hz = None;
        // The η model's truck: one tire per axle (two axles: the paper's half-car).
        let truck = match sc.vehicle.axles.len() {
            2 => "the two-axle half-car".to_string(),
            k => format!("the {k}-axle truck on one tire per axle"),
        };
        match bumpsweep::run_scenario(&one, "<single girder>", false) {
            Ok((_, r)) => println!(
                "single girder ({pick}, {truck}, both wheels bumped): peak {:.1} kN·m, static {:.1} kN·m, touchdown {:.6} s \
                 — the deck gives {:.1} kN·m, {:.1} kN·m, {:.6} s for girder {}{}",
                r.peak_moment.value / 1e3,
                r.static_moment / 1e3,
                r.t_touchdown,
                s.peak_moment_nm / 1e3,
                s.static_moment_nm / 1e3,
                s.t_touchdown_s,
                s.girder,
                if sc.bump.sides != bumpsweep::scenario::Sides::Both { " (one-sided drop here: no η equivalent)" } else { "" }
            ),
            Err(e) => println!("single girder ({pick}): {e}"),
        }
    }
}

fn threads_or_cores(t: Option<usize>) -> usize {
    t.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

fn axis_line(a: &bumpsweep::sweep::Axis) -> String {
    let show = |v: &toml::Value| match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    };
    let vals: Vec<String> = a
        .keys
        .iter()
        .zip(&a.values)
        .map(|(k, v)| {
            let range = if v.len() <= 4 {
                v.iter().map(show).collect::<Vec<_>>().join(", ")
            } else {
                format!("{}, {}, …, {}", show(&v[0]), show(&v[1]), show(&v[v.len() - 1]))
            };
            format!("{k} = [{range}]")
        })
        .collect();
    format!("{:>8} × {}", a.len(), vals.join("  zipped with  "))
}

fn plan(path: &std::path::Path, threads: Option<usize>) -> Result<(), Failure> {
    let sweep = Sweep::from_file(path)?;
    let threads = threads_or_cores(threads);
    println!("sweep       {} (sweep hash {})", sweep.file, runner::sweep_hash(&sweep));
    println!("axes        outermost first; the height axis innermost, so each group shares one model");
    for a in &sweep.axes {
        println!("  {}", axis_line(a));
    }
    if let Some(s) = &sweep.sample {
        println!("sample      {}: the `sample` axis above, every value drawn when the file is read", s.describe());
    }
    let ch = runner::Chunking::new(&sweep, runner::PART_ROWS);
    println!("scenarios   {} in {} group(s) of {}", sweep.len(), sweep.groups(), sweep.group_len());
    println!("parts       {} summary part(s) of ≤ {} scenarios", ch.chunks, ch.groups_per_chunk * sweep.group_len());
    // Estimate from a sample solved exactly as `run` does (the first groups, up to 64 scenarios or 1 s).
    let (per, n, failed) = runner::time_sample(&sweep, 64, std::time::Duration::from_secs(1));
    println!(
        "estimate    {} on {threads} thread(s) ({:.0} µs per scenario over a {n}-scenario sample{})",
        runner::hms(per * sweep.len() as f64 / threads as f64),
        per * 1e6,
        if failed > 0 { format!(", {failed} of them failed") } else { String::new() }
    );
    if let Some(l) = &sweep.limit {
        println!(
            "limit       criterion {}, tolerance {} m, bracket [{}, {}] m, {} configuration(s)",
            l.criterion.name(),
            l.tolerance,
            l.bracket.0,
            l.bracket.1,
            sweep.groups()
        );
    }
    Ok(())
}

fn run(path: &std::path::Path, mut opts: RunOptions, shard: Option<&str>, strict: bool) -> Result<(), Failure> {
    // From the start: a signal during the set-up (reading and checking a large sweep takes seconds) is a clean stop too.
    install_stop_handlers();
    let sweep = Sweep::from_file_with(path, Validation::SamplesLater)?;
    check_sweep(&sweep, strict, true)?;
    let name = path.display().to_string();
    opts.shard = match shard {
        Some(s) => Some(runner::parse_shard(s).map_err(|m| InputError::new(&name, "--shard", m))?),
        None => runner::shard_from_env()
            .map_err(|m| InputError::new(&name, "", format!("shard from the environment: {m}")))?,
    };
    let threads = threads_or_cores(opts.threads);
    stopped_in_setup()?;
    let rep = runner::run(&sweep, &opts)?;
    let shard = opts.shard.map_or(String::new(), |(k, n)| format!(" (shard {k}/{n})"));
    let sum = opts.out.join("summary");
    if rep.interrupted && rep.solved == 0 {
        eprintln!(
            "interrupted before any scenario was solved{shard}: no part written; finish with the same command and \
             --resume"
        );
        return Err(Interrupted);
    }
    if rep.solved == 0 {
        println!("nothing to do{shard}: all {} scenarios are already in {}", rep.shard_scenarios, sum.display());
    } else {
        println!(
            "solved      {} scenarios{shard} in {:.2} s ({:.0}/s on {threads} threads){}",
            rep.solved,
            rep.seconds,
            rep.solved as f64 / rep.seconds,
            if rep.kept > 0 { format!("; {} kept from an earlier run", rep.kept) } else { String::new() }
        );
    }
    println!(
        "results     {}/**/*.parquet  ({} part(s) written now; provenance in {}/manifest*.json)",
        sum.display(),
        rep.parts_written,
        opts.out.display()
    );
    println!(
        "read them   duckdb -c \"SELECT bump_height_m, lateral_m, peak_moment_Nm, daf FROM read_parquet('{}/**/*.parquet') ORDER BY scenario_id LIMIT 10\"",
        sum.display()
    );
    if rep.interrupted {
        eprintln!(
            "interrupted: {} scenarios solved now are kept as complete parts; finish with the same command and --resume",
            rep.solved
        );
        return Err(Interrupted);
    }
    let failed = rep.failures.total();
    if failed > 0 {
        // By kind (numbers masked, their ranges shown), the ten largest.
        eprintln!("failed      {failed} scenario(s), {} kind(s) of failure:", rep.failures.kinds());
        let (lines, more, in_more) = rep.failures.summary(10);
        for (n, msg) in lines {
            eprintln!("  {n:>8} × {msg}");
        }
        if more > 0 {
            eprintln!("  … and {more} more kind(s) ({in_more} scenario(s)); every row's message is in `status`");
        }
        return Err(Failed(failed));
    }
    Ok(())
}

/// A path as a shell word ([`status::shell_word`]).
fn shell_path(p: &std::path::Path) -> String {
    status::shell_word(&p.display().to_string())
}

fn limits(
    path: &std::path::Path,
    out: &std::path::Path,
    threads: Option<usize>,
    strict: bool,
    mode: limit_progress::Mode,
) -> Result<(), Failure> {
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Mutex;
    // From the start, as `run`: a stop during the set-up writes nothing.
    install_stop_handlers();
    let sweep = Sweep::from_file_with(path, Validation::SamplesLater)?;
    check_sweep(&sweep, strict, false)?;
    let name = path.display().to_string();
    let spec = sweep.limit.clone().ok_or_else(|| InputError::new(&name, "limit", "the sweep has no [limit] table"))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::Output { path: out.to_path_buf(), message: e.to_string() })?;
    stopped_in_setup()?;
    let (checkpoint, mut kept) = match limit_progress::open(out, &sweep, &spec, mode)? {
        limit_progress::Start::Complete(file) => {
            println!(
                "nothing to do: {} already holds the limits of all {} configuration(s) of this sweep",
                file.display(),
                sweep.groups()
            );
            return Ok(());
        }
        limit_progress::Start::Search { checkpoint, kept } => (checkpoint, kept),
    };
    let total = sweep.groups();
    let todo: Vec<u64> = (0..total).filter(|g| !kept.contains_key(g)).collect();
    // Each configuration goes to the checkpoint as it finishes; once a stop
    // is asked no new one starts, and the ones in flight finish.
    let fresh: Mutex<Vec<limit::LimitResult>> = Mutex::new(Vec::with_capacity(todo.len()));
    let failure: Mutex<Option<Error>> = Mutex::new(None);
    let failed = AtomicBool::new(false);
    let t = std::time::Instant::now();
    pool.install(|| {
        todo.par_iter().for_each(|&g| {
            if runner::stop_requested() || failed.load(Ordering::Relaxed) {
                return;
            }
            let r = limit::search(&sweep, &spec, g);
            match checkpoint.append(&r) {
                Ok(()) => fresh.lock().unwrap_or_else(|p| p.into_inner()).push(r),
                Err(e) => {
                    failed.store(true, Ordering::Relaxed);
                    failure.lock().unwrap_or_else(|p| p.into_inner()).get_or_insert(e);
                }
            }
        })
    });
    let secs = t.elapsed().as_secs_f64();
    let synced = checkpoint.sync();
    if let Some(e) = failure.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(e.into());
    }
    synced?;
    let fresh = fresh.into_inner().unwrap_or_else(|p| p.into_inner());
    let (searched, solves): (usize, u32) = (fresh.len(), fresh.iter().map(|r| r.iterations).sum());
    let earlier = kept.len();
    for r in fresh {
        kept.insert(r.group, r);
    }
    if (kept.len() as u64) < total {
        if kept.is_empty() {
            checkpoint.remove()?;
            eprintln!("interrupted before any configuration was finished: nothing written; run the same command again");
        } else {
            let mut cmd = format!("bumpsweep limit {} --out {} --resume", shell_path(path), shell_path(out));
            if let Some(t) = threads {
                cmd.push_str(&format!(" --threads {t}"));
            }
            if strict {
                cmd.push_str(" --strict");
            }
            eprintln!(
                "interrupted: {} of {total} configurations done{}, kept in {}; finish with: {cmd}",
                kept.len(),
                if earlier > 0 { format!(" ({searched} now, {earlier} from an earlier run)") } else { String::new() },
                checkpoint.path().display()
            );
        }
        return Err(Interrupted);
    }
    // In group order, as an uninterrupted search: the same rows in the same order.
    let results: Vec<limit::LimitResult> = kept.into_values().collect();
    let file = out.join(limit_progress::RESULT);
    let mut table = limit::table(&sweep, &spec, &results);
    // What `limit --resume` checks before calling a finished table this one.
    table.provenance.push(("limit_hash".into(), limit_progress::limit_hash(&spec)));
    // The robust table first: limits.parquet is what marks the search finished.
    let robust = sweep.sample.as_ref().map(|_| bumpsweep::sweep::robust::robust(&sweep, &spec, &results));
    if let Some(rt) = &robust {
        io::robust::write(&out.join(io::robust::FILE), rt)?;
    }
    io::limits::write(&file, &table)?;
    checkpoint.remove()?;
    match &robust {
        None => {
            io::limits::print_table(&table);
            for r in &results {
                for w in limit::warnings(r) {
                    eprintln!("warning: configuration {}: {w}", r.group + 1);
                }
            }
        }
        Some(rt) => {
            io::robust::print_table(rt);
            // One line per kind of warning (its words without the numbers), not one per sample.
            let mut kinds: std::collections::BTreeMap<String, (usize, &str, u64)> = std::collections::BTreeMap::new();
            for r in &results {
                for w in limit::warnings(r) {
                    let kind: String = w.chars().filter(|c| !c.is_ascii_digit() && *c != '.').collect();
                    kinds.entry(kind).or_insert((0, w, r.group)).0 += 1;
                }
            }
            for (n, w, g) in kinds.into_values() {
                eprintln!("warning: {n} of {} per-sample row(s), e.g. configuration {}: {w}", results.len(), g + 1);
            }
            println!(
                "\nper-sample rows: {} ({} rows, one per sample and configuration); robust heights: {}",
                file.display(),
                results.len(),
                out.join(io::robust::FILE).display()
            );
        }
    }
    println!(
        "\n{searched} configuration(s) searched in {:.2} s ({:.1} ms of one thread each, {solves} solves){}; written to {}",
        secs,
        1e3 * secs * threads_or_cores(threads) as f64 / searched.max(1) as f64,
        if earlier > 0 { format!(", {earlier} kept from an interrupted run") } else { String::new() },
        file.display()
    );
    Ok(())
}

/// Prints the status of a run directory; exit 0 whether or not it is complete.
fn status(dir: &std::path::Path, json: bool) -> Result<(), Failure> {
    let st = bumpsweep::sweep::status::status(dir)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&st).expect("status serialises"));
    } else {
        print!("{}", st.text());
    }
    Ok(())
}

fn sensitivity(dir: &std::path::Path) -> Result<(), Failure> {
    use bumpsweep::sweep::sensitivity::{analyse, LIMIT_OUTPUTS};
    let refuse = |m: String| Other(Error::Output { path: dir.to_path_buf(), message: m });
    let sweep = match find_sweep(dir, &io::report::SweepNamed::read(dir)) {
        (_, Some(s)) => s,
        (io::report::SweepFile::Unnamed, None) => {
            return Err(refuse("no manifest naming a sweep file: not a `bumpsweep run` directory".into()))
        }
        (io::report::SweepFile::Changed { path, changes }, None) => {
            return Err(refuse(format!("the sweep file {} changed since the run ({changes})", path.display())))
        }
        (io::report::SweepFile::Invalid { path, error }, None) => {
            return Err(refuse(format!("the sweep file {} is no longer valid: {error}", path.display())))
        }
        (io::report::SweepFile::Missing { .. } | io::report::SweepFile::Same { .. }, None) => {
            return Err(refuse("the run's sweep file is not found".into()))
        }
    };
    let (table, dropped) = analyse(dir, &sweep)?;
    let out = dir.join("sensitivity.parquet");
    io::sensitivity::write(&out, &table)?;
    io::sensitivity::print_table(&table);
    if dropped.failed_rows > 0 || dropped.base_samples > 0 {
        println!(
            "dropped     {} base sample(s) over the configurations (A, B and every AB_i row of each), for {} failed scenario row(s) or rows not run",
            dropped.base_samples, dropped.failed_rows
        );
    }
    if dropped.null_values > 0 {
        println!("dropped     {} base sample(s) of single outputs whose value is null there", dropped.null_values);
    }
    if dropped.too_few > 0 {
        println!(
            "no indices  {} (configuration, output) pair(s) with fewer than 2 whole base samples",
            dropped.too_few
        );
    }
    match &dropped.limits_skipped {
        Some(why) => println!("no indices  {}: {why}", LIMIT_OUTPUTS.join(", ")),
        None if dropped.failed_searches > 0 => println!(
            "dropped     {} per-sample limit search(es) that failed (limits.parquet's search_failed), with their base samples",
            dropped.failed_searches
        ),
        None => {}
    }
    println!("sensitivity {} ({} rows)", out.display(), table.rows.len());
    Ok(())
}

fn report(dir: &std::path::Path, out: Option<PathBuf>, by: Option<&str>) -> Result<(), Failure> {
    let (file, sweep) = find_sweep(dir, &io::report::SweepNamed::read(dir));
    let html = io::report::build(dir, by, file, &ReportUpstream { sweep })?;
    let out = out.unwrap_or_else(|| dir.join("report.html"));
    io::atomic::write_bytes(&out, html.as_bytes())?;
    println!("report      {} ({} KiB)", out.display(), html.len() / 1024);
    Ok(())
}

/// What the report asks of the sweep file (when unchanged since the run) and of the solver.
struct ReportUpstream {
    sweep: Option<Sweep>,
}

impl io::report::Upstream for ReportUpstream {
    fn dead_load_moment(&self, scenario_id: u64, member: usize) -> Option<f64> {
        let sc = self.sweep.as_ref()?.scenario(scenario_id).ok()?;
        let m = bumpsweep::Model::build(&sc).ok()?;
        Some(m.bridge.dead_load_moment(member, m.gravity))
    }

    fn history(&self, wanted: &io::report::Wanted) -> Option<(bumpsweep::Model, bumpsweep::solver::History)> {
        let s = self.sweep.as_ref()?;
        let n = s.group_len();
        let group = match wanted.scenario_id {
            Some(id) => id / n,
            None => (0..s.groups()).find(|g| same_configuration(s, g * n, &wanted.values))?,
        };
        let mut sc = s.scenario(group * n).ok()?;
        sc.bump.height = wanted.height;
        let (model, r) = run_scenario(&sc, &s.file, true).ok()?;
        Some((model, r.history?))
    }

    fn failure_kinds(
        &self,
        statuses: &mut dyn Iterator<Item = &str>,
        shown: usize,
    ) -> (Vec<(u64, String)>, usize, u64) {
        let mut fails = runner::Failures::default();
        for s in statuses {
            fails.add(s);
        }
        fails.summary(shown)
    }
}

/// Whether scenario `id` of `s` has the swept `values` (as limits.parquet holds them; the height aside).
fn same_configuration(s: &Sweep, id: u64, values: &[(String, io::report::Swept)]) -> bool {
    use io::report::Swept;
    s.overrides(id).into_iter().filter(|(k, _)| *k != "bump.height").all(|(k, v)| {
        values.iter().find(|(key, _)| key == k).is_none_or(|(_, want)| match (want, v) {
            (Swept::Number(x), toml::Value::Float(f)) => x == f,
            (Swept::Number(x), toml::Value::Integer(i)) => *x == *i as f64,
            (Swept::Text(t), toml::Value::String(s)) => t == s,
            (Swept::Text(t), other) => *t == other.to_string(),
            _ => false,
        })
    })
}

/// Finds the sweep file the directory names (as the manifest or
/// limits.parquet stores it, often relative to where `run` was started): at
/// the manifest's absolute path, as given (relative to the current
/// directory), and relative to `dir` and each of its parents; the first
/// whose meaning hashes as the results' wins. With the sweep, when found unchanged.
fn find_sweep(dir: &std::path::Path, n: &io::report::SweepNamed) -> (io::report::SweepFile, Option<Sweep>) {
    use io::report::SweepFile;
    let Some(named) = n.named.as_deref() else { return (SweepFile::Unnamed, None) };
    let rel = PathBuf::from(named);
    let mut tried: Vec<PathBuf> = n.abs.iter().map(PathBuf::from).collect();
    tried.push(rel.clone());
    if rel.is_relative() {
        let base = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
        let name = rel.file_name().map(PathBuf::from);
        for anc in base.ancestors() {
            tried.push(anc.join(&rel));
            if let Some(n) = &name {
                tried.push(anc.join(n));
            }
        }
    }
    let mut seen = Vec::new();
    let mut first_problem = None;
    for p in &tried {
        let Ok(c) = std::fs::canonicalize(p) else { continue };
        if !c.is_file() || seen.contains(&c) {
            continue;
        }
        seen.push(c.clone());
        match Sweep::from_file(&c) {
            Ok(s) => {
                let h = runner::sweep_hash(&s);
                if n.hash.as_deref().is_none_or(|x| x == h) {
                    let facts = Box::new(sweep_facts(&s, h));
                    return (SweepFile::Same { path: c, facts }, Some(s));
                }
                if first_problem.is_none() {
                    let changes = format!(
                        "its hash is {h}, the run's {}{}",
                        n.hash.as_deref().unwrap_or("—"),
                        changes(&n.old, &s)
                    );
                    first_problem = Some(SweepFile::Changed { path: c, changes });
                }
            }
            Err(e) => {
                if first_problem.is_none() {
                    first_problem = Some(SweepFile::Invalid { path: c, error: e.to_string() });
                }
            }
        }
    }
    (first_problem.unwrap_or(SweepFile::Missing { tried }), None)
}

/// What changed in `s` against the manifest's record `old` of the run's sweep: ": a: x → y; …" (the first four), or nothing.
fn changes(old: &std::collections::BTreeMap<String, String>, s: &Sweep) -> String {
    let new = s.describe();
    let mut ch: Vec<String> = Vec::new();
    for (k, v) in &new {
        match old.get(k) {
            None if !old.is_empty() => ch.push(format!("{k} added ({v})")),
            Some(o) if o != v => ch.push(format!("{k}: {o} → {v}")),
            _ => {}
        }
    }
    ch.extend(old.keys().filter(|k| !new.contains_key(*k)).map(|k| format!("{k} removed")));
    let n = ch.len();
    ch.truncate(4);
    if n > 4 {
        ch.push(format!("… and {} more", n - 4));
    }
    if ch.is_empty() {
        String::new()
    } else {
        format!(": {}", ch.join("; "))
    }
}

/// What the report shows of an unchanged sweep file `s` of hash `hash`.
fn sweep_facts(s: &Sweep, hash: String) -> io::report::SweepFacts {
    use bumpsweep::sweep::{LimitGirder, Signal};
    let (sc, o) = (&s.base_scenario, &s.base_scenario.solver);
    let limit = s.limit.as_ref().map(|l| io::report::LimitFacts {
        threshold: l.min_signal.map(|t| match t {
            Signal::Strain(x) => io::report::Threshold::Strain(x),
            Signal::Accel(x) => io::report::Threshold::Accel(x),
        }),
        signal_margin: l.signal_margin,
        moment_basis: l.moment_basis.name().to_string(),
        girder: l.girder.map(|g| match g {
            LimitGirder::Governing => "governing (the member that reaches its target first)".into(),
            LimitGirder::Member(j) => format!("{}", j + 1),
        }),
        target: l.target,
        written: format!("{l:?}"),
    });
    io::report::SweepFacts {
        hash,
        described: s.describe(),
        options: format!(
            "method={:?} contact={:?} moment={:?} modes={} t_end={} accel_cutoff_hz={}",
            o.method, o.contact, o.moment, sc.bridge.modes, o.t_end, sc.output.accel_cutoff_hz
        ),
        limit,
    }
}

fn plot(
    source: &std::path::Path,
    out: &std::path::Path,
    x: Option<&str>,
    y: Option<&str>,
    by: Option<&str>,
) -> Result<(), Failure> {
    let p = bumpsweep::io::plot::render(source, x, y, by)?;
    p.write(out)?;
    println!("plot        {} ({} line(s), {} points)", out.display(), p.lines, p.points);
    Ok(())
}
