//! `flutterlab plugin check <library>`: load a controller plugin, print its manifest and ABI
//! version, and run it on the bundled chapter-10 scenario (`scenarios/smartbridge_ch10.ron`
//! with the controller replaced by the plugin) for 6 s: long enough for the deck's verdict
//! (more than the six cycles of its 1.74 Hz lowest mode the classifier needs) and for the
//! seed's 6 s metrics. "OK" means the plugin ran without a fault; the verdict is the deck's.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::error::{Context, Result, RigError, bail};
use controllers::plugin::{Manifest, PluginConfig, load_library};
use controllers::{ControllerConfig, SOFTWARE_LIMIT_DEG};
use scenarios::schema::Scenario;
use serde::Serialize;

use crate::run::{self, RunOptions, RunReport};

/// The scenario a plugin is checked on (flat plate, 10 m/s just below flutter, upwind edge
/// released from 25 mm).
pub const BUNDLED_SCENARIO: &str = include_str!("../../scenarios/smartbridge_ch10.ron");
/// Its name for messages.
pub const BUNDLED_SCENARIO_NAME: &str = "scenarios/smartbridge_ch10.ron (bundled)";
/// Default length of the check run, s (the seed's 6 s metric window; 10 cycles of the
/// 1.74 Hz lowest mode).
pub const DEFAULT_CHECK_DURATION_S: f64 = 6.0;

/// Options of a check.
#[derive(Clone, Debug)]
pub struct CheckOptions {
    /// Plugin parameters by name (others take their defaults).
    pub params: BTreeMap<String, f64>,
    /// Simulated time, s.
    pub duration_s: f64,
    /// Where to write the check run's recording; `None`: no recording.
    pub out_dir: Option<PathBuf>,
}

impl Default for CheckOptions {
    fn default() -> Self {
        Self {
            params: BTreeMap::new(),
            duration_s: DEFAULT_CHECK_DURATION_S,
            out_dir: None,
        }
    }
}

/// What `plugin check` found.
#[derive(Clone, Debug, Serialize)]
pub struct CheckReport {
    /// The library checked, as given.
    pub library: PathBuf,
    /// Its descriptor: name, version, description and parameter manifest.
    pub manifest: Manifest,
    /// The parameter values used, in manifest order.
    pub values: Vec<(String, f64)>,
    /// The report of the check run.
    pub run: RunReport,
}

impl CheckReport {
    /// Whether the check run completed without a fault.
    pub fn ok(&self) -> bool {
        self.run.completed
    }

    /// The report as `flutterlab plugin check` prints it: library, manifest, values, the
    /// run's report and the verdict.
    pub fn to_text(&self) -> String {
        let mut s = format!("library {}\n", self.library.display());
        s += &self.manifest.to_text();
        s += "check run values:";
        for (n, v) in &self.values {
            s += &format!(" {n}={v}");
        }
        s += "\n";
        s += &self.run.to_text();
        if self.ok() {
            s += &format!(
                "plugin check: OK (the plugin ran {:.1} s without a fault; the verdict above is the deck's response, not a pass mark)\n",
                self.run.simulated_s
            );
        } else {
            s += &format!("plugin check: FAILED ({})\n", self.run.outcome);
        }
        s
    }
}

/// The bundled scenario with the controller replaced by the plugin and the duration set.
pub fn check_scenario(library: &Path, opts: &CheckOptions) -> Result<(Scenario, String)> {
    let mut s: Scenario =
        scenarios::from_str_validated(BUNDLED_SCENARIO, BUNDLED_SCENARIO_NAME, &[])
            .map_err(RigError::part)?;
    s.name = format!("{}_plugin_check", s.name);
    s.run.duration_s = opts.duration_s;
    s.controller = ControllerConfig::Plugin(PluginConfig {
        library: library.to_path_buf(),
        params: opts.params.clone(),
        setpoint_limit_deg: SOFTWARE_LIMIT_DEG,
        step_budget_s: controllers::plugin::DEFAULT_STEP_BUDGET_S,
    });
    let issues = s.controller.check();
    if !issues.is_empty() {
        let text: Vec<String> = issues
            .iter()
            .map(|i| format!("controller.{}: {}", i.field, i.message))
            .collect();
        bail!("{}", text.join("; "));
    }
    // The recorded text: the bundled file and what the check replaced.
    let text = format!(
        "{BUNDLED_SCENARIO}\n// flutterlab plugin check: name = {:?}, run.duration_s = {}, \
         controller = Plugin((library: {:?}, params: {:?}))\n",
        s.name,
        opts.duration_s,
        library.display().to_string(),
        opts.params
    );
    Ok((s, text))
}

/// Load, describe and run a plugin.
pub fn check(library: &Path, opts: &CheckOptions) -> Result<CheckReport> {
    if !(opts.duration_s.is_finite() && opts.duration_s > 0.0) {
        bail!(
            "the check duration must be > 0 s, found {}",
            opts.duration_s
        );
    }
    let lib = load_library(library).map_err(RigError::part)?;
    let manifest = lib.manifest().clone();
    let (s, text) = check_scenario(library, opts)?;
    let values = manifest
        .resolve(&opts.params)
        .map_err(|v| RigError::Invalid(format!("{v:?}")))?;
    let values = manifest
        .params
        .iter()
        .map(|p| p.name.clone())
        .zip(values)
        .collect();
    let run_opts = RunOptions {
        out_dir: opts.out_dir.clone(),
        interrupt: None,
        viewer: None,
        ..Default::default()
    };
    let report = run::run(&s, &text, &run_opts)
        .with_context(|| format!("running the plugin {}", library.display()))?;
    Ok(CheckReport {
        library: library.to_path_buf(),
        manifest,
        values,
        run: report,
    })
}

/// Parse `name=value` of `--param`.
pub fn parse_param(s: &str) -> Result<(String, f64)> {
    let (k, v) = s
        .split_once('=')
        .with_context(|| format!("--param `{s}`: expected name=value"))?;
    let v: f64 = v
        .trim()
        .parse()
        .with_context(|| format!("--param `{s}`: `{v}` is not a number"))?;
    Ok((k.trim().to_string(), v))
}

/// The command: print the report (text or JSON); exit code 0 if the check run completed,
/// 1 if it stopped early (a plugin fault). Load and parameter errors are `Err` (exit 2).
pub fn cli_check(
    library: &Path,
    params: &[String],
    duration_s: f64,
    out_dir: Option<PathBuf>,
    json: bool,
) -> Result<ExitCode> {
    let params = params
        .iter()
        .map(|p| parse_param(p))
        .collect::<Result<BTreeMap<_, _>>>()?;
    let opts = CheckOptions {
        params,
        duration_s,
        out_dir,
    };
    let report = check(library, &opts)?;
    if json {
        println!(
            "{}",
            serde_json::to_string(&report).map_err(RigError::part)?
        );
    } else {
        print!("{}", report.to_text());
    }
    Ok(if report.ok() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
