//! Campaign manifests: a RON file listing measured runs with their conditions (rig
//! scenario, wind speed, control case and its parameters, pull-up release, repeat index).
//! Format: `docs/measurements.md`; example: `campaigns/example/campaign.ron`.
//!
//! Paths in the manifest are relative to the manifest's folder. Loading uses the scenario
//! loader ([`scenarios::from_str_validated`]), so errors name the manifest file, line,
//! column and field (`runs.2.wind_mps`). A run's scenario is its scenario file with the
//! run's conditions applied as `--set` overrides ([`LoadedCampaign::overrides`]), so a bad
//! condition is reported as the override that carries it.

use std::path::{Path, PathBuf};

use controllers::{AmplitudePhaseConfig, ControllerConfig, EdgeLaw, Gain, Timing};
use plant::release::{PreRelease, Release};
use scenarios::schema::Scenario;
use scenarios::{FieldIssue, Issues, Override, Validate};
use serde::{Deserialize, Serialize};
use smartbridge::DelayedLaw;

use crate::error::{MeasurementError, Result};
use crate::measurement::{Measurement, ReadOptions};

/// A campaign: a named list of runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Campaign {
    /// Short name.
    pub name: String,
    /// Free text (what, where, when).
    #[serde(default)]
    pub description: String,
    /// Values a run may leave out.
    #[serde(default, skip_serializing_if = "RunDefaults::is_empty")]
    pub defaults: RunDefaults,
    /// The runs.
    pub runs: Vec<CampaignRun>,
}

/// Campaign-level defaults: each applies to the runs that leave the field out.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunDefaults {
    /// Scenario file (relative to the manifest) of runs without `scenario`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scenario: Option<PathBuf>,
    /// Pull-up release of runs without `release`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub release: Option<Release>,
    /// Simulated duration of runs without `duration_s`, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    /// What the board did before the release in runs without `pre_release`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pre_release: Option<PreRelease>,
    /// Where the replay of runs without `start` starts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<StartState>,
}

/// Where the replay of a released run starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum StartState {
    /// At rest where the run's own lasers read at its first samples
    /// (`Release::from_laser_record`): a pull-up set by hand differs by millimetres from
    /// run to run, and the record says by how much. The manifest's release is the fallback
    /// when the record cannot fix it (fewer than three finite samples of a laser).
    #[default]
    FromLasers,
    /// The manifest's nominal release (type and height) as written.
    Nominal,
}

impl RunDefaults {
    fn is_empty(&self) -> bool {
        self == &RunDefaults::default()
    }
}

/// One measured run and the conditions it was taken under.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignRun {
    /// Unique identifier within the campaign (`v09_case2_r1`).
    pub id: String,
    /// The data file (`.csv` rig table or `.mcap` recording), relative to the manifest.
    pub data: PathBuf,
    /// The rig scenario file, relative to the manifest; empty (left out): the campaign's
    /// `defaults.scenario`.
    #[serde(default, skip_serializing_if = "is_empty_path")]
    pub scenario: PathBuf,
    /// Mean wind speed of the run, m/s (replaces the scenario's wind speed schedule).
    pub wind_mps: f64,
    /// The control case (default: keep the scenario's controller).
    #[serde(default)]
    pub control: ControlCase,
    /// Pull-up release (type and height); `None`: the campaign default, else the scenario's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub release: Option<Release>,
    /// Repeat index of runs under the same conditions (0, 1, ...).
    #[serde(default)]
    pub repeat: u32,
    /// Simulated duration, s; `None`: the campaign default, else the scenario's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    /// What the board did before the release (`Off`: it started with the release; `Held`:
    /// the law ran while the deck was held); `None`: the campaign default, else the
    /// scenario's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pre_release: Option<PreRelease>,
    /// Where the replay starts (`FromLasers`, the default, or `Nominal`); `None`: the
    /// campaign default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<StartState>,
    /// Further `--set path=value` overrides of the scenario, applied last.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub set: Vec<String>,
}

fn is_empty_path(p: &Path) -> bool {
    p.as_os_str().is_empty()
}

/// The control case of a run (the cases of ch. 10.1).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ControlCase {
    /// Keep the scenario file's controller.
    #[default]
    Scenario,
    /// All flaps fixed at 0° (case I).
    None,
    /// Leading-edge flaps follow the law, trailing at 0° (case II).
    Leading(DelayedLaw),
    /// Trailing-edge flaps follow the law, leading at 0° (case III).
    Trailing(DelayedLaw),
    /// Both edges follow the same law (case IV).
    Both(DelayedLaw),
}

impl ControlCase {
    /// The controller this case sets, `None` for [`ControlCase::Scenario`]. The law is the
    /// amplitude-phase controller the ch. 10 scenarios use (all sections, the default ±30°
    /// limit); `Leading(DelayedLaw { input: Pitch, gain: 1.2, delay_s: 0.135 })` is exactly
    /// `controllers::presets::ch10_case(Edges::Leading)`.
    pub fn controller(&self) -> Option<ControllerConfig> {
        let amp = |law: &DelayedLaw, leading: bool, trailing: bool| {
            let input = law.input;
            let gain = if input.is_heave() {
                Gain::RadPerM(law.gain)
            } else {
                Gain::RadPerRad(law.gain)
            };
            let edge = EdgeLaw {
                gain,
                timing: Timing::Delay {
                    delay_s: law.delay_s,
                },
            };
            ControllerConfig::AmplitudePhase(AmplitudePhaseConfig {
                input,
                leading: leading.then_some(edge),
                trailing: trailing.then_some(edge),
                sections: Default::default(),
                heave_positive: Default::default(),
                limit_deg: controllers::SOFTWARE_LIMIT_DEG,
            })
        };
        match self {
            ControlCase::Scenario => None,
            ControlCase::None => Some(ControllerConfig::Fixed(Default::default())),
            ControlCase::Leading(l) => Some(amp(l, true, false)),
            ControlCase::Trailing(l) => Some(amp(l, false, true)),
            ControlCase::Both(l) => Some(amp(l, true, true)),
        }
    }
}

impl Validate for Campaign {
    fn validate(&self) -> std::result::Result<(), Vec<FieldIssue>> {
        let mut is = Issues::new();
        if self.name.trim().is_empty() {
            is.push("name", "must not be empty");
        }
        if self.runs.is_empty() {
            is.push("runs", "a campaign needs at least one run");
        }
        if let Some(d) = self.defaults.duration_s {
            is.positive("defaults.duration_s", d);
        }
        for (i, r) in self.runs.iter().enumerate() {
            let f = |name: &str| format!("runs.{i}.{name}");
            if r.id.trim().is_empty() {
                is.push(f("id"), "must not be empty");
            } else if let Some(j) = self.runs[..i].iter().position(|o| o.id == r.id) {
                is.push(f("id"), format!("`{}` is also the id of run {j}", r.id));
            }
            if is_empty_path(&r.data) {
                is.push(f("data"), "must name a data file (.csv or .mcap)");
            }
            if is_empty_path(&r.scenario) && self.defaults.scenario.is_none() {
                is.push(
                    f("scenario"),
                    "no scenario file: give one here or in `defaults.scenario`",
                );
            }
            is.non_negative(&f("wind_mps"), r.wind_mps);
            if let Some(d) = r.duration_s {
                is.positive(&f("duration_s"), d);
            }
            if let ControlCase::Leading(l) | ControlCase::Trailing(l) | ControlCase::Both(l) =
                &r.control
            {
                is.finite(&f("control.gain"), l.gain);
                is.non_negative(&f("control.delay_s"), l.delay_s);
            }
            for (k, s) in r.set.iter().enumerate() {
                if let Err(e) = Override::parse(s) {
                    is.push(format!("runs.{i}.set.{k}"), e.to_string());
                }
            }
        }
        is.finish()
    }
}

/// A campaign read from its manifest, with the folder its paths are relative to.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedCampaign {
    /// The manifest file.
    pub path: PathBuf,
    /// Its folder (paths of the manifest are relative to it).
    pub dir: PathBuf,
    /// The campaign.
    pub campaign: Campaign,
}

fn ron_value<T: Serialize>(v: &T) -> String {
    // Serializing plain config enums and structs cannot fail.
    ron::to_string(v).unwrap_or_default()
}

impl LoadedCampaign {
    /// Reads and validates a manifest.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = scenarios::read_text(path).map_err(|e| match e {
            scenarios::ScenarioError::Io { source, .. } => MeasurementError::Io {
                path: path.to_path_buf(),
                what: "cannot read the campaign manifest",
                source,
            },
            // Not UTF-8: located at the first bad byte.
            source => MeasurementError::Manifest(source),
        })?;
        Self::from_str(&text, path)
    }

    /// Parses and validates manifest text as if read from `path`.
    pub fn from_str(text: &str, path: &Path) -> Result<Self> {
        let name = path.display().to_string();
        let campaign: Campaign =
            scenarios::from_str_validated(text, &name, &[]).map_err(MeasurementError::Manifest)?;
        Ok(Self {
            path: path.to_path_buf(),
            dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
            campaign,
        })
    }

    /// The runs.
    pub fn runs(&self) -> &[CampaignRun] {
        &self.campaign.runs
    }

    /// The run with this id.
    pub fn run(&self, id: &str) -> Option<&CampaignRun> {
        self.campaign.runs.iter().find(|r| r.id == id)
    }

    /// The run's data file (manifest folder joined with `data`).
    pub fn data_path(&self, run: &CampaignRun) -> PathBuf {
        self.dir.join(&run.data)
    }

    /// The run's scenario file (its own, else the campaign default), joined to the folder.
    pub fn scenario_path(&self, run: &CampaignRun) -> PathBuf {
        match (
            &self.campaign.defaults.scenario,
            is_empty_path(&run.scenario),
        ) {
            (Some(d), true) => self.dir.join(d),
            _ => self.dir.join(&run.scenario),
        }
    }

    /// The run's release after defaults (`None`: the scenario's own).
    pub fn release(&self, run: &CampaignRun) -> Option<Release> {
        run.release.or(self.campaign.defaults.release)
    }

    /// The run's simulated duration after defaults (`None`: the scenario's own), s.
    pub fn duration_s(&self, run: &CampaignRun) -> Option<f64> {
        run.duration_s.or(self.campaign.defaults.duration_s)
    }

    /// The run's pre-release after defaults (`None`: the scenario's own).
    pub fn pre_release(&self, run: &CampaignRun) -> Option<PreRelease> {
        run.pre_release.or(self.campaign.defaults.pre_release)
    }

    /// Where the run's replay starts, after defaults.
    pub fn start(&self, run: &CampaignRun) -> StartState {
        run.start
            .or(self.campaign.defaults.start)
            .unwrap_or_default()
    }

    /// The run's scenario ([`Self::scenario`]) started where its record says
    /// ([`Self::start`]): with `FromLasers`, a released run's release is replaced by
    /// `Release::Lasers` with the readings fitted to the data's first samples (raw lasers,
    /// before any processing); a run without a release, a `Nominal` start, or a record that
    /// cannot fix the state keep the manifest's release. Returns the scenario and the
    /// release it was started from.
    pub fn scenario_for_data(
        &self,
        run: &CampaignRun,
        data: &Measurement,
    ) -> Result<(Scenario, Option<Release>)> {
        let (mut s, _) = self.scenario(run)?;
        if self.start(run) == StartState::FromLasers
            && s.release.is_some()
            && let Some(r) = Release::from_laser_record(&data.t_s, &data.lasers_mm)
        {
            s.release = Some(r);
        }
        let release = s.release;
        Ok((s, release))
    }

    /// The run's conditions as `--set` overrides of its scenario, in order: wind, release,
    /// pre-release, controller, duration, then the run's own `set` list.
    pub fn overrides(&self, run: &CampaignRun) -> Vec<String> {
        let mut out = vec![format!(
            "wind.mean_speed=[(t_s: 0.0, speed_mps: {})]",
            ron_value(&run.wind_mps)
        )];
        if let Some(r) = self.release(run) {
            out.push(format!("release=Some({})", ron_value(&r)));
        }
        if let Some(p) = self.pre_release(run) {
            out.push(format!("pre_release={}", ron_value(&p)));
        }
        if let Some(c) = run.control.controller() {
            out.push(format!("controller={}", ron_value(&c)));
        }
        if let Some(d) = self.duration_s(run) {
            out.push(format!("run.duration_s={}", ron_value(&d)));
        }
        out.extend(run.set.iter().cloned());
        out
    }

    /// The run's scenario: its scenario file with [`LoadedCampaign::overrides`] applied,
    /// validated; also the file's text (as read, before the overrides). Errors name the
    /// run and the file, line and field, or the override that set the bad value.
    pub fn scenario(&self, run: &CampaignRun) -> Result<(Scenario, String)> {
        let wrap = |source| MeasurementError::Scenario {
            run: run.id.clone(),
            source,
        };
        let path = self.scenario_path(run);
        let name = path.display().to_string();
        let text = scenarios::read_text(&path).map_err(wrap)?;
        let overrides = self
            .overrides(run)
            .iter()
            .map(|s| Override::parse(s))
            .collect::<std::result::Result<Vec<_>, _>>()
            .map_err(wrap)?;
        let scenario = scenarios::from_str_validated(&text, &name, &overrides).map_err(wrap)?;
        Ok((scenario, text))
    }

    /// Reads the run's data file.
    pub fn read(&self, run: &CampaignRun, opts: &ReadOptions) -> Result<Measurement> {
        crate::read(&self.data_path(run), opts)
    }
}

/// Writes a campaign manifest (pretty RON, no extensions needed to read it back).
pub fn write(path: &Path, campaign: &Campaign) -> Result<()> {
    let pretty = ron::ser::PrettyConfig::new().struct_names(false);
    let text =
        ron::ser::to_string_pretty(campaign, pretty).map_err(|e| MeasurementError::Campaign {
            path: path.to_path_buf(),
            message: format!("cannot serialize: {e}"),
        })?;
    std::fs::write(path, text + "\n").map_err(|source| MeasurementError::Io {
        path: path.to_path_buf(),
        what: "cannot write the campaign manifest",
        source,
    })
}
