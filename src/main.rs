//! The `bumpsweep` command line: parses and validates, then hands over to the library.

use bumpsweep::{io, run_scenario, Error, Scenario, Summary};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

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
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Print the summary as one JSON object on stdout.
        #[arg(long)]
        json: bool,
        /// Write the time history to FILE (Parquet, or CSV when FILE ends in .csv).
        #[arg(long, value_name = "FILE")]
        history: Option<PathBuf>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let res = match cli.command {
        Command::Simulate {
            scenario,
            json,
            history,
        } => simulate(&scenario, json, history.as_deref()),
    };
    match res {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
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
) -> Result<(), Error> {
    let name = path.display().to_string();
    let sc = Scenario::from_file(path)?;
    let (model, resp) = run_scenario(&sc, &name, history.is_some())?;
    let summary = Summary::new(&sc, &model, &resp);
    if let (Some(p), Some(h)) = (history, resp.history.as_ref()) {
        io::history::write(p, &model, h)?;
    }
    if json {
        println!(
            "{}",
            serde_json::to_string(&summary).expect("summary serialises")
        );
    } else {
        print_human(&name, &sc, &summary, &resp);
        if let Some(p) = history {
            println!(
                "history     {} ({} samples)",
                p.display(),
                resp.history.as_ref().map_or(0, |h| h.t.len())
            );
        }
    }
    for w in &resp.warnings {
        eprintln!("warning: {w}");
    }
    Ok(())
}

fn print_human(name: &str, sc: &Scenario, s: &Summary, r: &bumpsweep::Response) {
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
    println!(
        "girder      {} (eta = {:.4}), section x = {:.3} m",
        s.girder, s.eta, sc.output.x
    );
    println!(
        "bump        h = {:.4} m under axle(s) {}, vehicle {:.0} kg at lateral {:.3} m",
        s.bump_height_m,
        axles.join(","),
        s.body_mass_kg,
        s.lateral_m
    );
    println!();
    println!(
        "Stage I     static moment {:>12.3} kN·m  (obstacle in place)",
        s.stage1_moment_nm / 1e3
    );
    if s.t_touchdown_s > 0.0 {
        println!(
            "Stage II    wheel falls; touchdown at t = {:.6} s",
            s.t_touchdown_s
        );
    } else {
        println!("Stage II    none: the obstacle is lower than the static tire compression");
    }
    println!(
        "Stage III   coupled free decay to t = {:.3} s",
        r.t_followed
    );
    println!();
    println!(
        "peak moment     {:>12.3} kN·m  at t = {:.5} s",
        s.peak_moment_nm / 1e3,
        s.t_peak_moment_s
    );
    println!(
        "min moment      {:>12.3} kN·m  at t = {:.5} s",
        s.min_moment_nm / 1e3,
        s.t_min_moment_s
    );
    println!(
        "static moment   {:>12.3} kN·m  (vehicle at rest, no obstacle)",
        s.static_moment_nm / 1e3
    );
    println!(
        "DAF             {:>12.4}       (impact coefficient {:.4})",
        s.daf, s.impact_coefficient
    );
    if let Some(d) = sc.bridge.design_moment {
        println!(
            "design moment   {:>12.3} kN·m  (peak uses {:.1} %)",
            d / 1e3,
            100.0 * s.peak_moment_nm / d
        );
    }
    match s.peak_strain {
        Some(e) => println!("peak strain     {:>12.3} µε", e * 1e6),
        None => println!("peak strain     (give bridge.y_bottom)"),
    }
    println!(
        "peak deflection {:>12.4} mm    at t = {:.5} s",
        s.peak_deflection_m * 1e3,
        s.t_peak_deflection_s
    );
    println!(
        "peak accel      {:>12.4} m/s²  at t = {:.5} s (modes ≤ {} Hz)",
        s.peak_accel_m_s2, s.t_peak_accel_s, sc.output.accel_cutoff_hz
    );
    match s.min_tire_force_n {
        Some(f) => println!(
            "min tire force  {:>12.3} kN    ({} lift-off(s))",
            f / 1e3,
            s.liftoffs
        ),
        None => println!("min tire force  (no landing maximum before t_end)"),
    }
}
