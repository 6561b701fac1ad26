//! The paper's catching experiment (III, Fig. 7): throws at the figure
//! running the catch show through the camera, perception, prediction and
//! IK, scored by the simulator's truth.
//!
//! [`run`] loads the show (its `paper` variant for the paper's method, if
//! it has one), has the experts aim over the calibration's feasible
//! catching region, plays [`CatchSetup::throws`] throws and scores them:
//! the catch rate inside the feasible region (by where each ball crossed
//! the plane, and by the anticipated catch point, the paper's measure),
//! overall and inside the regions the figure's own IK and torso twist
//! reach; how the figure's throws back ended; and the show's miss
//! detection. The show's verdict on a throw is the first state entered in
//! the throw's interval that is tagged [`MISS_TAG`] ("missed") or
//! [`CAUGHT_TAG`] ("caught": the figure throws the ball back), so a show
//! may name its states as it likes. The [`CatchReport`] is the JSON
//! `skyshow experiment catch` prints; [`CatchOutcome`] also holds each
//! throw's record and verdict (`--records`) and draws the success-rate map
//! (`--heatmap`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::ik::IkKind;
use crate::ik::map::Region;
use crate::prediction::{CatchPrediction, EstimatorKind};
use crate::show::Show;

use super::super::report::{HandOutcome, ThrowRecord};
use super::ExperimentError;
use super::catch_run::CatchRun;
use super::throw_back::ThrowBackSummary;
use crate::sim::WorldConfig;
use crate::sim::conditions::{Conditions, ConditionsName};
use crate::sim::thrower::{AimArea, Profile};

/// The tag of the states that mean "the figure missed the ball".
pub const MISS_TAG: &str = "miss";
/// The tag of the states that mean "the figure believes it holds the
/// ball" (the catch show's throw back).
pub const CAUGHT_TAG: &str = "caught";

/// One run of the catching experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct CatchSetup {
    pub show: PathBuf,
    pub throws: usize,
    pub seed: u64,
    pub profile: Profile,
    /// `Paper`: the paper's estimator and linear IK, and the show's `paper`
    /// variant (its timings) if it has one; `Skyshow`: the show as written.
    pub estimator: EstimatorKind,
    /// Seconds between throws.
    pub interval_s: f64,
    /// How far in front of the figure the guest sits.
    pub guest_m: f64,
    /// Record the run as a take (docs/RECORDING.md).
    pub record: Option<PathBuf>,
    /// Kind or hard (spin, a tilted frame, blur, a red shirt).
    pub conditions: ConditionsName,
}

impl CatchSetup {
    /// `throws` throws of the mixed profile at the show as written, one
    /// every 4 s, from a guest 2.5 m away (`skyshow experiment catch`'s
    /// defaults).
    pub fn new(show: &Path, throws: usize, seed: u64) -> CatchSetup {
        CatchSetup {
            show: show.to_path_buf(),
            throws,
            seed,
            profile: Profile::Mixed,
            estimator: EstimatorKind::Skyshow,
            interval_s: 4.0,
            guest_m: 2.5,
            record: None,
            conditions: ConditionsName::Kind,
        }
    }
}

/// The show's verdict on a throw.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The show entered a state tagged [`MISS_TAG`].
    Missed,
    /// The show entered a state tagged [`CAUGHT_TAG`].
    Caught,
}

/// One throw as the experiment saw it: a line of `--records`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ThrowVerdict {
    /// The simulator's record of the throw.
    pub record: ThrowRecord,
    /// It crossed the plane inside the feasible region.
    pub in_region: bool,
    /// The show's last anticipated catch for it.
    pub anticipated: Option<CatchPrediction>,
    /// The show's verdict (`null`: the show did not react).
    pub verdict: Option<Verdict>,
}

/// How the catching went.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CatchReport {
    /// `paper` or `skyshow`.
    pub config: String,
    /// The show variant run (`null`: as written).
    pub variant: Option<String>,
    pub profile: String,
    pub seed: u64,
    pub conditions: ConditionsName,
    pub throws: usize,
    /// By where the balls crossed the plane.
    pub in_region: InRegion,
    /// By the anticipated catch point (the paper's measure).
    pub in_region_anticipated: InRegionAnticipated,
    /// The region the torso twist adds (`null`: the show does not twist).
    pub in_twist_region: Option<TwistRegionScore>,
    /// The region the run's own IK reaches (`null`: not calibrated).
    pub in_own_region: Option<RegionScore>,
    pub overall_rate: f64,
    pub throw_back: ThrowBackSummary,
    pub miss_detection: MissDetection,
    pub wall_s: f64,
}

/// Throws that crossed the plane inside the feasible region.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InRegion {
    pub throws: usize,
    pub caught: usize,
    pub rate: f64,
    pub region_m2: f64,
    /// What the hand did with them, by outcome.
    pub hand_outcomes: BTreeMap<String, usize>,
}

/// Throws whose anticipated catch fell inside the feasible region.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct InRegionAnticipated {
    /// Throws with an anticipated catch at all.
    pub tracked: usize,
    pub throws: usize,
    pub caught: usize,
    pub rate: f64,
}

/// Throws inside the feasible region turned by the torso twist.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TwistRegionScore {
    pub twist_max_rad: f64,
    pub region_m2: f64,
    pub throws: usize,
    pub rate: f64,
}

/// Throws inside a region.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RegionScore {
    pub region_m2: f64,
    pub throws: usize,
    pub rate: f64,
}

/// The show's verdicts against what the hand did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MissDetection {
    pub accuracy: f64,
    /// Said missed (or nothing) with the ball held.
    pub false_positives: usize,
    /// Said caught (threw) with the ball not held.
    pub false_negatives: usize,
    /// The false negatives by what the hand did.
    pub false_negatives_by_hand: BTreeMap<String, usize>,
    /// Throws the show gave no verdict on.
    pub undecided: usize,
}

/// The report, every throw's verdict, and what the map needs.
#[derive(Debug, Clone)]
pub struct CatchOutcome {
    pub report: CatchReport,
    /// In throw order.
    pub throws: Vec<ThrowVerdict>,
    /// The paper's feasible region (the linear model's).
    pub region: Region,
    /// The calibration's default hand position (x, y), metres.
    pub default_hand_m: Option<(f64, f64)>,
}

impl CatchOutcome {
    /// Draws the success-rate map over the plane (PNG at `path`).
    pub fn write_heatmap(&self, path: &Path) -> Result<(), ExperimentError> {
        let r = &self.report;
        let title = format!(
            "catching ({}): {:.0}% inside the feasible region, {:.0}% overall, {} throws",
            r.config,
            100.0 * r.in_region.rate,
            100.0 * r.overall_rate,
            r.throws
        );
        crate::ik::map::write_rate_png(
            path,
            &title,
            &self.region,
            &points(&self.throws),
            self.default_hand_m,
        )
        .map_err(|source| ExperimentError::Draw {
            path: path.to_path_buf(),
            source,
        })
    }

    /// One JSON line per throw (`--records`).
    pub fn records_jsonl(&self) -> String {
        let mut lines = String::new();
        for t in &self.throws {
            // A record is numbers, names and options: it always serialises.
            if let Ok(line) = serde_json::to_string(t) {
                lines.push_str(&line);
                lines.push('\n');
            }
        }
        lines
    }
}

/// Where each throw crossed the plane, and whether it was caught.
fn points(throws: &[ThrowVerdict]) -> Vec<(f64, f64, bool)> {
    throws
        .iter()
        .filter_map(|t| {
            t.record
                .plane
                .map(|p| (p.x_m, p.y_m, t.record.hand == HandOutcome::Held))
        })
        .collect()
}

/// Throws in `region`, and the rate caught.
fn inside(points: &[(f64, f64, bool)], region: &Region) -> (usize, f64) {
    let inside: Vec<_> = points
        .iter()
        .filter(|p| region.contains(p.0, p.1))
        .collect();
    (
        inside.len(),
        inside.iter().filter(|p| p.2).count() as f64 / inside.len().max(1) as f64,
    )
}

/// A hand outcome as the report names it.
fn outcome_name(hand: HandOutcome) -> String {
    format!("{hand:?}").to_lowercase()
}

/// Runs the catching experiment.
pub fn run(setup: &CatchSetup) -> Result<CatchOutcome, ExperimentError> {
    let CatchSetup {
        show: ref show_path,
        throws,
        seed,
        profile,
        estimator: config,
        interval_s,
        guest_m,
        ref record,
        conditions,
    } = *setup;
    let started = std::time::Instant::now();
    let variant = match config {
        EstimatorKind::Paper => Some("paper"),
        EstimatorKind::Skyshow => None,
    };
    let load = |v| Show::load_variant(show_path, v).map_err(ExperimentError::Show);
    let mut show = load(None)?;
    // A show without a `paper` variant runs as written.
    if let Some(v) = variant.filter(|v| show.variant_names.iter().any(|n| n == v)) {
        show = load(Some(v))?;
    }
    show.estimator = config;
    show.ik = match config {
        EstimatorKind::Paper => IkKind::Linear,
        EstimatorKind::Skyshow => IkKind::Local,
    };
    let figure = show.figure.clone();
    let evaluation = show.calibration.evaluation.clone().unwrap_or_default();
    let region = Region::from_json(&evaluation["linear_feasible_map"])
        .ok_or(ExperimentError::NoFeasibleMap)?;
    let own_region = Region::from_json(
        &evaluation[if config == EstimatorKind::Paper {
            "linear_feasible_map"
        } else {
            "local_feasible_map"
        }],
    );
    let default_hand = evaluation["default_hand_m"]
        .as_array()
        .and_then(|v| Some((v.first()?.as_f64()?, v.get(1)?.as_f64()?)));
    let mut wc =
        WorldConfig::new(&figure, seed, profile).with_conditions(Conditions::named(conditions));
    wc.max_throws = Some(throws);
    wc.throw_interval_s = interval_s;
    wc.plane_z_m = show.calibration.plane_z_m;
    wc.guest_distance_m = guest_m;
    // The experts cover the paper's feasible catching region (both
    // configurations get the same throws).
    wc.expert_area = Some(AimArea {
        cell_m: region.cell_m,
        centres_m: region.cell_centres_m(),
    });
    let colors = show.colors.clone();
    let record = record.as_ref().map(|path| {
        let metadata = [
            ("seed".to_string(), seed.to_string()),
            ("experiment".to_string(), "catch".to_string()),
            (
                "variant".to_string(),
                variant.unwrap_or_default().to_string(),
            ),
        ];
        crate::record::RecordConfig::for_show(Some(path.clone()), None, &show, metadata.into())
    });
    let mut run = CatchRun::run(show, wc, colors, seed, false, record)?;
    // The region the torso twist adds, if the show let the torso twist.
    let twist_max_rad = Some(run.rt.twist_allowed_max_rad).filter(|&t| t > 0.0);
    let mut records = std::mem::take(&mut run.records);
    records.extend(run.log.take_open());
    records.sort_by_key(|r| r.throw);

    // The show's verdict on each throw: the first miss or caught state
    // entered after its release (a throw started is a ball believed caught).
    let missed_states = run.rt.show.states_tagged(MISS_TAG);
    let caught_states = run.rt.show.states_tagged(CAUGHT_TAG);
    let decisions: Vec<(f64, Verdict)> = run
        .rt
        .history
        .iter()
        .filter_map(|t| {
            if missed_states.contains(&t.to.as_str()) {
                Some((t.t_s, Verdict::Missed))
            } else if caught_states.contains(&t.to.as_str()) {
                Some((t.t_s, Verdict::Caught))
            } else {
                None
            }
        })
        .collect();
    let (mut in_n, mut in_ok, mut all_ok) = (0usize, 0usize, 0usize);
    let (mut correct, mut false_pos, mut false_neg, mut undecided) =
        (0usize, 0usize, 0usize, 0usize);
    // The paper's measure (III, Fig. 7): by the anticipated catch point.
    let (mut anticipated_n, mut anticipated_in_n, mut anticipated_in_ok) = (0usize, 0usize, 0usize);
    let mut outcomes_in_region = BTreeMap::<String, usize>::new();
    // False negatives by what the hand did (the show threw an empty hand).
    let mut missed_but_thrown = BTreeMap::<String, usize>::new();
    let mut verdicts = Vec::with_capacity(records.len());
    for r in records {
        let caught = r.hand == HandOutcome::Held;
        let in_region = r.plane.is_some_and(|p| region.contains(p.x_m, p.y_m));
        if in_region {
            *outcomes_in_region.entry(outcome_name(r.hand)).or_default() += 1;
            in_n += 1;
            in_ok += usize::from(caught);
        }
        all_ok += usize::from(caught);
        // The throw's anticipated catch: the last tracked throw whose
        // predicted catch falls between its release and the next throw.
        let anticipated = run
            .anticipated
            .values()
            .rev()
            .find(|p| p.t_catch_s >= r.t_release_s && p.t_catch_s < r.t_release_s + interval_s)
            .copied();
        if let Some(p) = anticipated {
            anticipated_n += 1;
            if region.contains(p.x_m, p.y_m) {
                anticipated_in_n += 1;
                anticipated_in_ok += usize::from(caught);
            }
        }
        let decision = decisions
            .iter()
            .find(|(t, _)| *t >= r.t_release_s && *t <= r.t_release_s + interval_s)
            .map(|d| d.1);
        match (decision, caught) {
            (Some(Verdict::Missed), false) | (Some(Verdict::Caught), true) => correct += 1,
            (Some(Verdict::Missed), true) => false_pos += 1,
            (Some(Verdict::Caught), false) => {
                false_neg += 1;
                *missed_but_thrown.entry(outcome_name(r.hand)).or_default() += 1;
            }
            // The show never reacted: it did not throw with an empty hand.
            (None, false) => {
                correct += 1;
                undecided += 1;
            }
            (None, true) => {
                false_pos += 1;
                undecided += 1;
            }
        }
        verdicts.push(ThrowVerdict {
            record: r,
            in_region,
            anticipated,
            verdict: decision,
        });
    }
    let n = verdicts.len().max(1);
    let points = points(&verdicts);
    let report = CatchReport {
        config: config.to_string(),
        variant: run.rt.show.variant.clone(),
        profile: profile.to_string(),
        seed,
        conditions,
        throws: verdicts.len(),
        in_region: InRegion {
            throws: in_n,
            caught: in_ok,
            rate: in_ok as f64 / in_n.max(1) as f64,
            region_m2: region.area_m2(),
            hand_outcomes: outcomes_in_region,
        },
        in_region_anticipated: InRegionAnticipated {
            tracked: anticipated_n,
            throws: anticipated_in_n,
            caught: anticipated_in_ok,
            rate: anticipated_in_ok as f64 / anticipated_in_n.max(1) as f64,
        },
        in_twist_region: own_region.as_ref().zip(twist_max_rad).map(|(r, max)| {
            let r = r.turned(max);
            let (throws, rate) = inside(&points, &r);
            TwistRegionScore {
                twist_max_rad: max,
                region_m2: r.area_m2(),
                throws,
                rate,
            }
        }),
        in_own_region: own_region.map(|r| {
            let (throws, rate) = inside(&points, &r);
            RegionScore {
                region_m2: r.area_m2(),
                throws,
                rate,
            }
        }),
        overall_rate: all_ok as f64 / n as f64,
        throw_back: ThrowBackSummary::of(&run.log.throw_backs, guest_m),
        miss_detection: MissDetection {
            accuracy: correct as f64 / n as f64,
            false_positives: false_pos,
            false_negatives: false_neg,
            false_negatives_by_hand: missed_but_thrown,
            undecided,
        },
        wall_s: started.elapsed().as_secs_f64(),
    };
    Ok(CatchOutcome {
        report,
        throws: verdicts,
        region,
        default_hand_m: default_hand,
    })
}
