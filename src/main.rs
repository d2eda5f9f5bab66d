//! `flutterlab`: the command-line program.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use scenarios::Override;
use scenarios::schema::Scenario;

use rig::flutter_analysis::{self, FlutterMethod};
use rig::run::{self, RunOptions};

/// Time-domain aeroelastic simulator for bridge decks with actively controlled flaps.
#[derive(Parser)]
#[command(name = "flutterlab", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Predict the flutter (and divergence) speed of a scenario's deck in the frequency domain.
    Flutter {
        /// Scenario file (RON).
        scenario: PathBuf,
        /// Solver.
        #[arg(long, value_enum, default_value = "theodorsen")]
        method: MethodArg,
        /// Derivatives to drop (set to zero), e.g. `H4,A4`.
        #[arg(long, value_delimiter = ',')]
        drop: Vec<String>,
        /// Override a scenario field: `path=value` (repeatable).
        #[arg(long = "set")]
        set: Vec<String>,
        /// Eigen method: also print the frequency and damping ratio of every structural mode
        /// at this wind speed, m/s.
        #[arg(long)]
        at: Option<f64>,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Run a scenario in the time domain, write its recording and print a summary.
    Run(RunArgs),
    /// Identify the structure and the flutter derivatives from a campaign (ch. 10 method).
    Identify {
        /// Campaign manifest (RON).
        campaign: PathBuf,
        /// Output folder for the identified scenario and the JSON.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Passes that shift the modes' frequencies by the previous pass's fits in the coupled
        /// inversion (0: the default, 3; the seed's Eq 10.15 is `IdentifyConfig::seed_method`).
        #[arg(long, default_value_t = 0)]
        mode_correction_passes: usize,
        /// Print the JSON instead of the tables.
        #[arg(long)]
        json: bool,
    },
    /// Measure simulated seconds per wall second (full and ideal actuators, no recording).
    Bench {
        /// Scenario file (RON).
        #[arg(default_value = "scenarios/smartbridge_ch10.ron")]
        scenario: PathBuf,
        /// Simulated seconds per repeat.
        #[arg(long, default_value_t = 20.0)]
        duration_s: f64,
        /// Repeats (the median is reported).
        #[arg(long, default_value_t = 3)]
        repeats: usize,
        /// Only this case (by id, repeatable; default all): full_dc_motor,
        /// full_dc_motor_exact, full_dc_motor_turbulent, ideal, ideal_exact,
        /// ideal_exact_control_rate.
        #[arg(long = "case")]
        cases: Vec<String>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Controller plugins.
    Plugin {
        #[command(subcommand)]
        command: PluginCommand,
    },
    /// Generate a synthetic measurement campaign from a known model (noise, quantization, dropouts).
    Synth {
        /// Campaign spec (RON).
        spec: PathBuf,
        /// Output folder (default `out/<name>`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Seed of every random draw, instead of the spec's: a replicate of the same
        /// campaign (the same runs and truth, other noise, jitter, structure and turbulence).
        #[arg(long)]
        seed: Option<u64>,
    },
    /// Replay every run of a campaign through the model and report where it fails.
    Compare {
        /// Campaign manifest (RON).
        campaign: PathBuf,
        /// Write DIR/report.json (and the HTML report).
        #[arg(long)]
        report: Option<PathBuf>,
        /// Write measured and model traces to a Rerun recording.
        #[arg(long)]
        rrd: Option<PathBuf>,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Run a parameter sweep (docs/sweeps.md): a tidy CSV table and plots.
    Sweep {
        /// Sweep file (RON).
        sweep: PathBuf,
        /// Output folder for `<name>.csv` and the plots.
        #[arg(long, default_value = "out/sweeps")]
        out: PathBuf,
        /// Threads (default: one per core).
        #[arg(long)]
        threads: Option<usize>,
        /// Run only the points whose index % N == K, e.g. `--shard 0/4`.
        #[arg(long)]
        shard: Option<String>,
        /// Do not draw plots.
        #[arg(long)]
        no_plots: bool,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Exit 1 when any point did not converge (by default such points are data, and
        /// the sweep fails only when a point errs or none converged).
        #[arg(long)]
        strict: bool,
    },
    /// Join the shard tables of a sweep, checking that they cover it exactly once.
    SweepMerge {
        /// The sweep file the shards ran.
        sweep: PathBuf,
        /// Shard tables (CSV).
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        /// Output table (default: `<name>.csv` beside the first shard).
        #[arg(long, short)]
        output: Option<PathBuf>,
        /// Do not draw plots.
        #[arg(long)]
        no_plots: bool,
    },
    /// Rank candidate effects by how much of a campaign's residual each explains.
    Diagnose {
        /// Campaign manifest (RON).
        campaign: PathBuf,
        /// Candidate effects (default: the library's continuous ones), e.g. `wake_shadowing`.
        #[arg(long = "candidate")]
        candidates: Vec<String>,
        /// Write DIR/diagnosis.json and DIR/ladder.html.
        #[arg(long)]
        report: Option<PathBuf>,
        /// Write measured and ladder-model traces to a Rerun recording.
        #[arg(long)]
        rrd: Option<PathBuf>,
        /// Print the diagnosis as JSON.
        #[arg(long)]
        json: bool,
        /// Prior width of a nuisance parameter, `NAME=WIDTH` (relative; 0 fixes it at the
        /// nominal), e.g. `--prior heave_frequency=0.005`.
        #[arg(long = "prior")]
        priors: Vec<String>,
    },
    /// Fit named effects on a campaign and write the extended scenario.
    Fit {
        /// Campaign manifest (RON).
        campaign: PathBuf,
        /// Effects to fit jointly (library names, e.g. `wake_shadowing`).
        #[arg(long = "effect", required = true, num_args = 1..)]
        effects: Vec<String>,
        /// The extended scenario (default `<campaign dir>/<scenario>_fitted.ron`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Write DIR/diagnosis.json and DIR/ladder.html.
        #[arg(long)]
        report: Option<PathBuf>,
        /// Print the ladder as JSON.
        #[arg(long)]
        json: bool,
        /// Prior width of a nuisance parameter, `NAME=WIDTH` (as for `diagnose`).
        #[arg(long = "prior")]
        priors: Vec<String>,
    },
    /// Run the regression suite against the stored baselines (regression/<name>.csv).
    Regress {
        /// Rewrite the baselines (deliberately) and say what changed.
        #[arg(long)]
        rebaseline: bool,
        /// Only the case of this name.
        #[arg(long)]
        only: Option<String>,
        /// Tolerance on each channel's max error normalized by the baseline channel's range.
        #[arg(long, default_value_t = rig::regress::DEFAULT_TOLERANCE)]
        tolerance: f64,
        /// Folder of the baselines.
        #[arg(long, default_value = "regression")]
        dir: PathBuf,
    },
    /// Export a recording as the rig-style measurement table.
    Export {
        /// Recording (.mcap).
        recording: PathBuf,
        /// Write CSV (the rig's columns).
        #[arg(long)]
        csv: bool,
        /// Output file (default: the recording's name with .csv).
        #[arg(long, short)]
        output: Option<PathBuf>,
    },
}

/// The arguments of `flutterlab run`.
#[derive(clap::Args)]
struct RunArgs {
    /// Scenario file (RON).
    scenario: PathBuf,
    /// Output folder for the MCAP recording.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Override a scenario field: `path=value` (repeatable).
    #[arg(long = "set")]
    set: Vec<String>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    json: bool,
    /// Also write a Rerun recording (.rrd).
    #[arg(long, conflicts_with_all = ["spawn", "connect"])]
    rrd: Option<PathBuf>,
    /// Stream to a newly spawned Rerun viewer (`rerun` on the PATH).
    #[arg(long)]
    spawn: bool,
    /// Stream to a running Rerun viewer, e.g. 127.0.0.1:9876.
    #[arg(long, conflicts_with = "spawn")]
    connect: Option<String>,
    /// Run even when the recording is estimated beyond 2 GB.
    #[arg(long)]
    force: bool,
    /// Exaggerate the deck's motion in the viewer's 3-D view (e.g. 10: a 14 mm heave
    /// drawn as 140 mm); the plots keep true values.
    #[arg(long)]
    scale: Option<f64>,
    /// No progress bar (it appears on runs that take more than 2 s of wall time).
    #[arg(long)]
    quiet: bool,
}

#[derive(Subcommand)]
enum PluginCommand {
    /// Load a plugin, print its manifest and ABI version, run it for 6 s on the bundled ch. 10 scenario.
    Check {
        /// The plugin's shared library.
        library: PathBuf,
        /// A plugin parameter: `name=value` (repeatable).
        #[arg(long = "param")]
        param: Vec<String>,
        /// Simulated time of the check run, s.
        #[arg(long, default_value_t = rig::plugin_check::DEFAULT_CHECK_DURATION_S)]
        duration_s: f64,
        /// Write the check run's recording to this folder.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum MethodArg {
    Theodorsen,
    Eigen,
    Selberg,
}

fn load(path: &Path, set: &[String]) -> Result<(Scenario, String)> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading the scenario {}", path.display()))?;
    let overrides = set
        .iter()
        .map(|s| Override::parse(s))
        .collect::<Result<Vec<_>, _>>()?;
    let scenario: Scenario =
        scenarios::from_str_validated(&text, &path.display().to_string(), &overrides)?;
    Ok((scenario, text))
}

/// The MCAP magic every recording starts with.
const MCAP_MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// `flutterlab export --csv`: the recording's frames as the rig table, written by the
/// rig-table writer (time to 1 ns, values to at most 4 decimals, docs/measurements.md).
/// Refuses a file that is not a recording; says when the recording was cut off. Returns the
/// lines to print.
fn export_csv(recording: &Path, out: &Path) -> Result<Vec<String>> {
    use std::io::Read;
    let mut magic = [0u8; 8];
    let mut f = std::fs::File::open(recording)
        .with_context(|| format!("export: cannot open {}", recording.display()))?;
    let n = f.read(&mut magic).unwrap_or(0);
    if n < 8 || &magic != MCAP_MAGIC {
        anyhow::bail!(
            "export: {} is not a flutterlab recording (an MCAP file starts with the bytes \\x89MCAP0\\r\\n)",
            recording.display()
        );
    }
    let rec = recorder::read_recording(recording)
        .map_err(|e| anyhow::anyhow!("export: {}", rig::error::chain_text(&e)))?;
    if rec.frames.is_empty() {
        eprintln!(
            "export: note: the recording {} holds no frames{}; the table has its header only",
            recording.display(),
            match &rec.end {
                recorder::EndOfData::Truncated { reason } => format!(" (it is cut off: {reason})"),
                recorder::EndOfData::Complete => String::new(),
            }
        );
    }
    if rec.frames.is_empty() {
        std::fs::write(out, format!("{}\n", recorder::RIG_CSV_COLUMNS.join(",")))
            .map_err(|e| anyhow::anyhow!("export: cannot write {}: {e}", out.display()))?;
        return Ok(vec![format!(
            "wrote {} (header only: no frames)",
            out.display()
        )]);
    }
    let m = measurements::Measurement::from_frames_named(
        &rec.frames,
        rec.header.step_ns,
        recording,
        &measurements::ReadOptions::default(),
    )
    .map_err(|e| anyhow::anyhow!("export: {}", rig::error::chain_text(&e)))?;
    measurements::write_rig_csv(out, &m)
        .map_err(|e| anyhow::anyhow!("export: {}", rig::error::chain_text(&e)))?;
    let last = rec.frames.last().map_or(0.0, |f| rec.time_s(f.step));
    let mut lines = vec![format!(
        "wrote {} ({} rows, 0 to {last:.3} s)",
        out.display(),
        rec.frames.len()
    )];
    if let recorder::EndOfData::Truncated { reason } = &rec.end {
        lines.push(format!(
            "note: the recording is cut off after t = {last:.3} s ({reason}); the table holds the frames before the cut"
        ));
    }
    Ok(lines)
}

fn main() -> ExitCode {
    match real_main() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            // Work stopped by Ctrl-C exits 130, as a run does.
            if campaign::interrupted_in(e.as_ref()).is_some() {
                return ExitCode::from(130);
            }
            ExitCode::from(run::error_exit_code(e.as_ref()))
        }
    }
}

/// A flag that Ctrl-C sets (a second Ctrl-C while stopping is ignored; the work ends at its
/// next check).
fn interrupt_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    let _ = ctrlc::set_handler(move || f.store(true, Ordering::SeqCst));
    flag
}

/// `flutterlab flutter`: the flutter analysis of a scenario (`at`: the modes at one speed,
/// m/s).
fn flutter(
    scenario: &Path,
    method: MethodArg,
    drop: &[String],
    set: &[String],
    at: Option<f64>,
    json: bool,
) -> Result<ExitCode> {
    let (s, _) = load(scenario, set)?;
    let method = match method {
        MethodArg::Theodorsen => FlutterMethod::Theodorsen,
        MethodArg::Eigen => FlutterMethod::Eigen,
        MethodArg::Selberg => FlutterMethod::Selberg,
    };
    if at.is_some() && method != FlutterMethod::Eigen {
        anyhow::bail!("--at needs --method eigen");
    }
    let mut report = flutter_analysis::analyze(&s, method, drop)?;
    if let Some(u) = at {
        report.modes_at = Some(flutter_analysis::ModesAtSpeed {
            speed_mps: u,
            modes: flutter_analysis::modes_at(&s, u, drop)?,
        });
    }
    if json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print!("{}", report.to_text());
    }
    Ok(ExitCode::SUCCESS)
}

/// `flutterlab bench`: the speed cases on a scenario, `duration_s` simulated each, the
/// median of `repeats`.
fn bench(
    scenario: &Path,
    duration_s: f64,
    repeats: usize,
    cases: &[String],
    json: bool,
) -> Result<ExitCode> {
    let (s, _) = load(scenario, &[])?;
    let cases = rig::bench::bench(&s, duration_s, repeats, cases)?;
    if json {
        println!("{}", serde_json::to_string(&cases)?);
    } else {
        for c in &cases {
            println!(
                "{:<42} {:>8.1} x real time ({} s simulated in {:.3} s, median of {repeats})",
                c.name, c.realtime_ratio, c.simulated_s, c.wall_s
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `flutterlab regress`: the bundled cases against their stored baselines (exit code 1 on a
/// difference).
fn regress(
    rebaseline: bool,
    only: Option<String>,
    tolerance: f64,
    dir: PathBuf,
) -> Result<ExitCode> {
    let opts = rig::regress::RegressOptions {
        dir,
        only,
        tolerance,
        rebaseline,
        ..Default::default()
    };
    let report = rig::regress::regress(&opts)?;
    print!("{}", report.to_text());
    Ok(if report.pass() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// `flutterlab export`: a recording as a rig CSV table (`output`, or the recording's name
/// with `.csv`).
fn export(recording: &Path, csv: bool, output: Option<PathBuf>) -> Result<ExitCode> {
    if !csv {
        anyhow::bail!("export: choose a format (--csv)");
    }
    let out = output.unwrap_or_else(|| recording.with_extension("csv"));
    for line in export_csv(recording, &out)? {
        eprintln!("{line}");
    }
    Ok(ExitCode::SUCCESS)
}

/// `flutterlab sweep`: the points of a sweep file (exit code 1 when the sweep failed, 130
/// when interrupted).
fn run_sweep(
    sweep: &Path,
    out: &Path,
    threads: Option<usize>,
    shard: Option<String>,
    no_plots: bool,
    quiet: bool,
    strict: bool,
) -> Result<ExitCode> {
    let flag = interrupt_flag();
    let opts = campaign::sweep::SweepOptions {
        threads,
        shard: shard
            .map(|s| campaign::sweep::Shard::parse(&s))
            .transpose()?,
        progress: !quiet,
        interrupt: Some(flag),
        partial: None,
    };
    match campaign::sweep::cli_sweep(sweep, out, &opts, !no_plots) {
        Ok(o) => Ok(if o.is_failure(strict) {
            ExitCode::from(1)
        } else {
            ExitCode::SUCCESS
        }),
        Err(e) if e.interrupted().is_some() => {
            eprintln!("flutterlab sweep: {e}");
            Ok(ExitCode::from(130))
        }
        Err(e) => Err(e.into()),
    }
}

/// `flutterlab run` once the scenario is loaded: run it, print its report (JSON or text),
/// and the exit code of how it stopped.
fn run_scenario(s: &Scenario, text: &str, opts: &RunOptions, json: bool) -> Result<ExitCode> {
    let report = run::run(s, text, opts)?;
    if json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print!("{}", report.to_text());
    }
    let code = report.stop_kind.exit_code();
    if !report.completed {
        eprintln!("flutterlab run: {} (exit code {code})", report.stop_reason);
    }
    Ok(ExitCode::from(code))
}

/// `flutterlab diagnose`: which candidate effects explain a campaign's measurements.
fn diagnose(
    campaign: &Path,
    candidates: &[String],
    report: Option<PathBuf>,
    rrd: Option<PathBuf>,
    json: bool,
    priors: Vec<String>,
) -> Result<ExitCode> {
    let out = campaign::diagnose::CliOutputs {
        report_dir: report,
        rrd,
        json,
        priors,
        quiet: false,
    };
    campaign::diagnose::cli_diagnose(campaign, candidates, &out)?;
    Ok(ExitCode::SUCCESS)
}

/// `flutterlab run`: load, run with the recorder and the viewer sinks asked for, print.
fn run(a: RunArgs) -> Result<ExitCode> {
    let RunArgs {
        scenario,
        out,
        set,
        json,
        rrd,
        spawn,
        connect,
        force,
        quiet,
        scale,
    } = a;
    let (s, text) = load(&scenario, &set)?;
    let opts = RunOptions {
        out_dir: Some(out),
        interrupt: Some(interrupt_flag()),
        viewer: rrd
            .map(viewer::Sink::Save)
            .or(spawn.then_some(viewer::Sink::Spawn))
            .or(connect.map(viewer::Sink::Connect)),
        max_recording_bytes: (!force).then_some(run::DEFAULT_MAX_RECORDING_BYTES),
        progress: !quiet && !json,
        viewer_scale: scale,
    };
    run_scenario(&s, &text, &opts, json)
}

/// `flutterlab compare`.
fn compare(
    campaign: &Path,
    report: Option<PathBuf>,
    rrd: Option<PathBuf>,
    json: bool,
) -> Result<ExitCode> {
    let outputs = campaign::report::CliOutputs {
        report_dir: report,
        rrd,
        json,
    };
    campaign::report::cli(campaign, &outputs)?;
    Ok(ExitCode::SUCCESS)
}

/// `flutterlab fit`.
fn fit(
    campaign: &Path,
    effects: &[String],
    out: Option<PathBuf>,
    report: Option<PathBuf>,
    json: bool,
    priors: Vec<String>,
) -> Result<ExitCode> {
    let outputs = campaign::diagnose::CliOutputs {
        report_dir: report,
        rrd: None,
        json,
        priors,
        quiet: false,
    };
    campaign::diagnose::cli_fit(campaign, effects, out, &outputs)?;
    Ok(ExitCode::SUCCESS)
}

fn real_main() -> Result<ExitCode> {
    let cli = Cli::parse();
    match cli.command {
        Command::Flutter {
            scenario,
            method,
            drop,
            set,
            at,
            json,
        } => flutter(&scenario, method, &drop, &set, at, json),
        Command::Run(a) => run(a),
        Command::Identify {
            campaign,
            out,
            mode_correction_passes,
            json,
        } => Ok(campaign::identify::cli(
            &campaign,
            &out,
            mode_correction_passes,
            json,
        )?),
        Command::Bench {
            scenario,
            duration_s,
            repeats,
            cases,
            json,
        } => bench(&scenario, duration_s, repeats, &cases, json),
        Command::Plugin {
            command:
                PluginCommand::Check {
                    library,
                    param,
                    duration_s,
                    out,
                    json,
                },
        } => Ok(rig::plugin_check::cli_check(
            &library, &param, duration_s, out, json,
        )?),
        Command::Synth { spec, out, seed } => {
            campaign::synth::cli(&spec, out, seed)?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Compare {
            campaign,
            report,
            rrd,
            json,
        } => compare(&campaign, report, rrd, json),
        Command::Sweep {
            sweep,
            out,
            threads,
            shard,
            no_plots,
            quiet,
            strict,
        } => run_sweep(&sweep, &out, threads, shard, no_plots, quiet, strict),
        Command::SweepMerge {
            sweep,
            shards,
            output,
            no_plots,
        } => {
            campaign::sweep::cli_merge(&sweep, &shards, output, !no_plots)?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Diagnose {
            campaign,
            candidates,
            report,
            rrd,
            json,
            priors,
        } => diagnose(&campaign, &candidates, report, rrd, json, priors),
        Command::Fit {
            campaign,
            effects,
            out,
            report,
            json,
            priors,
        } => fit(&campaign, &effects, out, report, json, priors),
        Command::Regress {
            rebaseline,
            only,
            tolerance,
            dir,
        } => regress(rebaseline, only, tolerance, dir),
        Command::Export {
            recording,
            csv,
            output,
        } => export(&recording, csv, output),
    }
}
