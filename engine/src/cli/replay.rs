//! `skyshow replay TAKE.mcap [--show EDITED.yaml] [--fast]`: a take's
//! camera findings played into the loop again, with the show the take ran
//! (from the files it carries) or an edited one; prints the decision trace
//! and where it first differs from the take.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use clap::Args;

use skyshow::clock::{Clock, PacedClock, SimClock};
use skyshow::record::replay::{self, first_divergence};
use skyshow::record::{Take, topics::TransitionRecord};
use skyshow::show::Show;
use skyshow::show::runtime::ShowRuntime;

use super::record::RecordArgs;

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The take (an MCAP file that `skyshow run` recorded).
    pub take: PathBuf,
    /// Replay against this show instead of the files the take carries.
    #[arg(long)]
    pub show: Option<PathBuf>,
    /// The show variant (default: the one the take ran).
    #[arg(long)]
    pub variant: Option<String>,
    /// As fast as the CPU allows instead of at the take's own pace.
    #[arg(long)]
    pub fast: bool,
    /// Print only the summary, not every line of the trace.
    #[arg(long)]
    pub quiet: bool,
    /// Throw the take's throws again at the simulated figure running the
    /// show (a simulated take only): did the edit catch those balls?
    #[arg(long)]
    pub world: bool,
    #[command(flatten)]
    pub record: RecordArgs,
}

pub fn run(a: ReplayArgs) -> anyhow::Result<i32> {
    anyhow::ensure!(
        !a.record.record_frames,
        "--record-frames: a replay has no camera images to record (a take keeps what perception found)"
    );
    let take = match Take::open(&a.take) {
        Ok(t) => t,
        Err(e) => {
            errln!(
                "skyshow replay: error: {}",
                skyshow::diag::printable_lines(&e.to_string())
            );
            return Ok(1);
        }
    };
    if let Some(why) = &take.truncated {
        errln!(
            "skyshow replay: warning: {}: {}",
            a.take.display(),
            skyshow::diag::printable_lines(why)
        );
    }
    let changed = replay::changed_on_disk(&take);
    if !changed.is_empty() {
        outln!(
            "skyshow replay: the take's files differ from the ones on disk: {}",
            skyshow::diag::printable_lines(&changed.join(", "))
        );
    }
    if let Some(r) = &a.record.record
        && same_file(r, &a.take)
    {
        errln!(
            "skyshow replay: error: --record {}: that is the take being replayed: choose another name",
            r.display()
        );
        return Ok(1);
    }
    // A private folder of our own (removed when dropped), never a name
    // someone could have planted a link at.
    let scratch = tempfile::Builder::new()
        .prefix("skyshow-replay-")
        .tempdir()
        .map_err(|e| anyhow::anyhow!("cannot make a temporary folder for the take's files: {e}"))?;
    let unpacked = scratch.path().to_path_buf();
    let show_path = match &a.show {
        Some(p) => p.clone(),
        None => match replay::unpack(&take, &unpacked) {
            Ok(p) => p,
            Err(e) => {
                errln!(
                    "skyshow replay: error: {}: {}",
                    a.take.display(),
                    skyshow::diag::printable_lines(&e)
                );
                return Ok(1);
            }
        },
    };
    if a.world {
        world(&a, &take, &show_path, &unpacked)
    } else {
        let from_take = a.show.is_none().then_some(unpacked.as_path());
        replay_with(&a, &take, &show_path, from_take)
    }
}

fn same_file(a: &std::path::Path, b: &std::path::Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// Replays `take` against the show at `show_path`; `unpacked` is where the
/// take's own files went, if it replays against them (its reloads are then
/// made again).
fn replay_with(
    a: &ReplayArgs,
    take: &Take,
    show_path: &std::path::Path,
    unpacked: Option<&std::path::Path>,
) -> anyhow::Result<i32> {
    let variant = a
        .variant
        .clone()
        .or_else(|| take.run.get("variant").cloned().filter(|v| !v.is_empty()));
    // Paths inside the take's unpacked copy read as the paths it recorded.
    let tidy = |text: &str| match unpacked {
        Some(dir) => text.replace(&dir.display().to_string(), ""),
        None => text.to_string(),
    };
    let show = match Show::load_variant(show_path, variant.as_deref()) {
        Ok(s) => s,
        Err(d) => {
            let whose = if unpacked.is_some() {
                " (in the files the take carries)"
            } else {
                ""
            };
            errln!(
                "{}{whose}",
                skyshow::diag::printable_lines(&tidy(&d.to_string()))
            );
            return Ok(1);
        }
    };
    let joints: Vec<String> = show.figure.joints.iter().map(|j| j.name.clone()).collect();
    anyhow::ensure!(
        joints == take.joints(),
        "{}: the show's figure has other joints than the take's figure ({} against {}): replay needs the same figure",
        show_path.display(),
        joints.len(),
        take.joints().len()
    );
    let rate_hz = take_rate(take);
    anyhow::ensure!(
        show.figure.control_rate_hz == rate_hz,
        "{}: the show's figure runs at {} Hz, the take at {rate_hz} Hz: replay needs the take's rate",
        show_path.display(),
        show.figure.control_rate_hz
    );
    let seed: u64 = take
        .run
        .get("seed")
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| anyhow::anyhow!("{}: the take has no seed", a.take.display()))?;
    let mut metadata = BTreeMap::new();
    metadata.insert("seed".to_string(), seed.to_string());
    metadata.insert("replay_of".to_string(), a.take.display().to_string());
    metadata.insert("variant".to_string(), variant.clone().unwrap_or_default());
    let mut recorder = super::record::start(
        a.record.path(&a.take, false),
        a.record.live()?,
        &show,
        metadata,
        false,
        &a.record.allow_origin,
    )?;
    let clock: Arc<dyn Clock> = if a.fast {
        Arc::new(SimClock::new())
    } else {
        Arc::new(PacedClock::new())
    };
    let ticks = take.ticks.len();
    outln!(
        "skyshow replay: {} ({} ticks of the show, {:.1} s, {} frames) against {}, {}",
        a.take.display(),
        ticks,
        ticks as f64 / show.figure.control_rate_hz,
        take.observations.len(),
        match &a.show {
            Some(p) => p.display().to_string(),
            None => "the show it recorded".to_string(),
        },
        if a.fast {
            "as fast as the CPU allows"
        } else {
            "at the take's pace"
        }
    );
    let accepted = take.reloads.iter().filter(|r| r.accepted).count();
    let reloads = match unpacked {
        Some(dir) => match replay::reloads(take, dir, show_path, variant.as_deref()) {
            Ok(r) => r,
            Err(e) => {
                errln!(
                    "skyshow replay: error: {}: {}",
                    a.take.display(),
                    skyshow::diag::printable_lines(&tidy(&e))
                );
                return Ok(1);
            }
        },
        None => {
            if accepted > 0 {
                outln!(
                    "skyshow replay: the take reloaded its files {accepted} times; against --show those reloads are not made"
                );
            }
            Vec::new()
        }
    };
    let started = std::time::Instant::now();
    let rt = ShowRuntime::new(show, seed);
    // Ctrl-C or SIGTERM ends the replay as it ends a run (and its
    // temporary folder is removed).
    let stop = skyshow::runtime::StopFlag::new();
    stop.install_signal_handlers()?;
    let run = replay::replay(take, rt, reloads, clock, recorder.as_mut(), stop)?;
    let wall_s = started.elapsed().as_secs_f64();
    if !a.quiet {
        for line in &run.lines {
            outln!("{}", skyshow::diag::printable_lines(&tidy(line)));
        }
    }
    let (transition, setpoints) = first_divergence(take, &run);
    match (&transition, &setpoints) {
        (None, None) if take.truncated.is_some() => outln!(
            "skyshow replay: the same as the take as far as it goes: its {} transitions and {} setpoints, bit for bit (the replay went on to {} setpoints)",
            take.transitions.len(),
            take.safe.len().min(run.safe.len()),
            run.safe.len()
        ),
        (None, None) => outln!(
            "skyshow replay: the same as the take: {} transitions and {} setpoints, bit for bit",
            run.transitions.len(),
            run.safe.len()
        ),
        _ => {
            if let Some(d) = &transition {
                outln!(
                    "skyshow replay: first divergence: {}",
                    skyshow::diag::printable_lines(&d.to_string())
                );
            } else {
                outln!("skyshow replay: the transitions are the take's");
            }
            // A live take that missed ticks cannot be made again tick for
            // tick: say so, with where the first was missed.
            let missed: Vec<&skyshow::record::topics::TickRecord> =
                take.ticks.iter().filter(|t| t.skipped_before > 0).collect();
            if let Some(first) = missed.first() {
                outln!(
                    "skyshow replay: the take missed {} ticks while it was recorded (the first before tick {}, {:.2} s; the machine was busy): replay makes every tick, so it cannot match the take from there",
                    missed.iter().map(|t| t.skipped_before).sum::<u64>(),
                    first.tick,
                    first.tick as f64 / take_rate(take)
                );
            }
            if let Some(d) = &setpoints {
                outln!(
                    "skyshow replay: first setpoint divergence: {}",
                    skyshow::diag::printable_lines(&d.to_string())
                );
            }
        }
    }
    outln!(
        "skyshow replay: states entered, recorded -> now: {}",
        skyshow::diag::printable_lines(&entered(&take.transitions, &run.transitions))
    );
    outln!(
        "skyshow replay: {} ticks with the ease to rest, in {wall_s:.2} s ({:.0}x real time)",
        run.report.ticks,
        run.report.ticks as f64 / take_rate(take) / wall_s.max(1e-9)
    );
    if let Some(r) = recorder
        && let Some(line) = super::record::finished(r)
    {
        outln!("{line}");
    }
    Ok(0)
}

fn take_rate(take: &Take) -> f64 {
    take.run
        .get("rate_hz")
        .and_then(|s| s.parse().ok())
        .unwrap_or(30.0)
}

/// How often each state was entered, recorded and now, for the states
/// where the two differ (or all, if none differ).
fn entered(recorded: &[TransitionRecord], now: &[TransitionRecord]) -> String {
    let mut counts: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
    for t in recorded {
        counts.entry(&t.to).or_default().0 += 1;
    }
    for t in now {
        counts.entry(&t.to).or_default().1 += 1;
    }
    let differ: Vec<String> = counts
        .iter()
        .filter(|(_, (a, b))| a != b)
        .map(|(s, (a, b))| format!("{s} {a} -> {b}"))
        .collect();
    if differ.is_empty() {
        format!("the same ({} states)", counts.len())
    } else {
        differ.join(", ")
    }
}

/// `--world`: the take's simulated world built again from its seed and
/// settings, the same throws thrown at the figure running `show_path`;
/// the throws' verdicts, recorded and now.
fn world(
    a: &ReplayArgs,
    take: &Take,
    show_path: &std::path::Path,
    scratch: &std::path::Path,
) -> anyhow::Result<i32> {
    let get = |k: &str| take.run.get(k).cloned().unwrap_or_default();
    anyhow::ensure!(
        get("camera") == "Sim",
        "{}: --world throws a simulated take's throws again; this take {}",
        a.take.display(),
        match get("camera").as_str() {
            "" => "is not one of `skyshow run`".to_string(),
            c => format!("had the camera {c}"),
        }
    );
    let recorded = verdicts(&take.logs);
    // In the replay's own scratch folder unless --record names one.
    let world_take = a
        .record
        .record
        .clone()
        .unwrap_or_else(|| scratch.join("world.mcap"));
    let parse = |k: &str| -> anyhow::Result<Option<f64>> {
        match take.run.get(k) {
            None => Ok(None),
            Some(v) => v.parse().map(Some).map_err(|_| {
                anyhow::anyhow!("{}: the take's {k} `{v}` is not a number", a.take.display())
            }),
        }
    };
    let args = super::show::RunArgs {
        show: show_path.to_path_buf(),
        fast: a.fast,
        camera: skyshow::camera::CameraSpec::Sim,
        ros2_color: None,
        ros2_depth: None,
        ros2_info: None,
        // A take cut short (a killed run) is thrown again as far as it went.
        throws: if take.truncated.is_some() {
            Some(recorded.len().max(1))
        } else {
            parse("throws")?
                .map(|n| n as usize)
                .or(Some(recorded.len().max(1)))
        },
        seed: get("seed")
            .parse()
            .map_err(|_| anyhow::anyhow!("{}: the take has no seed", a.take.display()))?,
        profile: Some(
            get("profile")
                .parse()
                .map_err(|e| anyhow::anyhow!("{}: the take's thrower: {e}", a.take.display()))?,
        ),
        interval_s: parse("interval_s")?,
        output: "sim".into(),
        patch: None,
        no_reload: true,
        no_realtime: false,
        quiet: a.quiet,
        view: None,
        status_s: 0.0,
        variant: a
            .variant
            .clone()
            .or_else(|| Some(get("variant")).filter(|v| !v.is_empty())),
        guest_m: parse("guest_m")?.unwrap_or(2.5),
        // Takes from before the conditions were recorded ran in a kind world.
        conditions: match take.run.get("conditions") {
            None => skyshow::sim::conditions::ConditionsName::Kind,
            Some(c) => c
                .parse()
                .map_err(|e| anyhow::anyhow!("{}: the take's conditions: {e}", a.take.display()))?,
        },
        // Takes from before scenes were recorded were filmed in the studio.
        scene: match take.run.get("scene") {
            None => None,
            Some(s) => Some(
                s.parse()
                    .map_err(|e| anyhow::anyhow!("{}: the take's scene: {e}", a.take.display()))?,
            ),
        },
        // However the edited show plays, no longer than the take and 10 s.
        max_s: Some(take.ticks.len() as f64 / take_rate(take) + 10.0),
        record: RecordArgs {
            record: Some(world_take.clone()),
            no_record: false,
            foxglove: a.record.foxglove.clone(),
            allow_origin: a.record.allow_origin.clone(),
            record_frames: false,
        },
    };
    outln!(
        "skyshow replay --world: the take's {} throws again, at the figure running {}",
        recorded.len(),
        show_path.display()
    );
    let outcome = super::show::run_show(args)?;
    if outcome.code != 0 && outcome.verdicts.is_empty() {
        // The show did not run (its error is said above).
        let _ = std::fs::remove_file(&world_take);
        return Ok(outcome.code);
    }
    let again = Take::open(&world_take);
    if a.record.record.is_none() {
        let _ = std::fs::remove_file(&world_take);
    }
    // The same throws? The releases in the truth, recorded and now; the
    // verdicts compare only throws that were the same.
    let was = releases(&take.truth);
    let same_throws = match again {
        _ if was.is_empty() => {
            outln!(
                "skyshow replay --world: the take has no releases in its truth to check the throws against; the verdicts may compare other balls"
            );
            recorded.len()
        }
        Ok(again) => {
            let now = releases(&again.truth);
            let same = was.iter().zip(&now).take_while(|(x, y)| x == y).count();
            if same >= was.len().min(now.len()) {
                outln!(
                    "skyshow replay --world: the throws are the take's ({same} releases the same)"
                );
                recorded.len()
            } else {
                outln!(
                    "skyshow replay --world: the throws differ from the take's from release {} on: only the {same} before it are compared",
                    same + 1
                );
                same
            }
        }
        Err(e) => {
            outln!("skyshow replay --world: cannot check the throws: {e}");
            recorded.len()
        }
    };
    let recorded: BTreeMap<usize, bool> = recorded.into_iter().take(same_throws).collect();
    let now: BTreeMap<usize, bool> = outcome
        .verdicts
        .iter()
        .copied()
        .filter(|(k, _)| recorded.contains_key(k))
        .collect();
    let mut changed = Vec::new();
    for (throw, was) in &recorded {
        match now.get(throw) {
            Some(n) if n == was => {}
            Some(n) => changed.push(format!(
                "throw {throw}: {} recorded, {} now",
                word(*was),
                word(*n)
            )),
            None => changed.push(format!(
                "throw {throw}: {} recorded, not thrown now",
                word(*was)
            )),
        }
    }
    for line in &changed {
        outln!("skyshow replay --world: {line}");
    }
    let caught = |v: &mut dyn Iterator<Item = bool>| v.filter(|c| *c).count();
    outln!(
        "skyshow replay --world: caught {} of {} recorded, {} of {} now{}",
        caught(&mut recorded.values().copied()),
        recorded.len(),
        caught(&mut now.values().copied()),
        now.len(),
        if changed.is_empty() && !recorded.is_empty() {
            "; every throw went as it did"
        } else {
            ""
        }
    );
    Ok(outcome.code)
}

fn word(caught: bool) -> &'static str {
    if caught { "caught" } else { "missed" }
}

/// The simulator's verdicts in a take's log (`sim: throw 3 caught (Held)`).
fn verdicts(logs: &[(u64, String)]) -> BTreeMap<usize, bool> {
    logs.iter()
        .filter_map(|(_, line)| {
            let rest = line.strip_prefix("sim: throw ")?;
            let mut words = rest.split(' ');
            let n: usize = words.next()?.parse().ok()?;
            Some((n, words.next()? == "caught"))
        })
        .collect()
}

/// The releases among the truth's events, as written.
fn releases(truth: &[serde_json::Value]) -> Vec<String> {
    truth
        .iter()
        .flat_map(|t| t["events"].as_array().cloned().unwrap_or_default())
        .filter_map(|e| e.as_str().map(str::to_string))
        .filter(|e| e.starts_with("Released"))
        .collect()
}
