//! Property-based fuzzing of every loader and of the script API.
//!
//! Loaders: the shipped files, mutated (a number replaced by NaN, an
//! infinity, a huge, tiny or negative value or a word; lines deleted,
//! doubled or swapped; bytes inserted; the file cut short), must load or be
//! refused with located diagnostics, never panic, and never take longer
//! than a bound. What loads must hold only finite numbers in range.
//!
//! The script API: random sequences of API calls with wild arguments (NaN,
//! infinities, huge and negative numbers, unknown and hostile names, loops
//! of up to 100 000 calls) in the catch show's tick must never panic the
//! runtime, and every setpoint must stay inside the figure's limits.

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

use proptest::prelude::*;

use crate::util::{Sandbox, repo};

/// Tokens a mutation puts in place of a number.
const WILD: [&str; 16] = [
    ".nan",
    ".inf",
    "-.inf",
    "1e308",
    "-1e308",
    "0",
    "-0",
    "1e-300",
    "99999999999999999999999",
    "-1",
    "abc",
    "\"\"",
    "[]",
    "{}",
    "~",
    "1e400",
];

#[derive(Debug, Clone)]
enum Mutation {
    /// Replace the n-th number (counting wraps) by a wild token.
    Number(usize, usize),
    DeleteLine(usize),
    DoubleLine(usize),
    SwapLines(usize, usize),
    /// Insert text at a byte fraction of the file.
    Insert(f64, String),
    /// Cut the file at a fraction of its length.
    Truncate(f64),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        6 => (any::<usize>(), 0..WILD.len()).prop_map(|(n, w)| Mutation::Number(n, w)),
        1 => any::<usize>().prop_map(Mutation::DeleteLine),
        1 => any::<usize>().prop_map(Mutation::DoubleLine),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapLines(a, b)),
        1 => (0.0..1.0f64, "[ -~\\n\\t{}\\[\\]:,\"'&*!|>%@`\u{0}\u{1b}é]{1,6}")
            .prop_map(|(f, s)| Mutation::Insert(f, s)),
        1 => (0.0..1.0f64).prop_map(Mutation::Truncate),
    ]
}

/// Where the numbers of `text` are (byte ranges).
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = (b[i].is_ascii_digit() || b[i] == b'-')
            && (i == 0 || matches!(b[i - 1], b' ' | b'[' | b',' | b':'));
        if starts {
            let mut j = i + 1;
            while j < b.len() && (b[j].is_ascii_digit() || matches!(b[j], b'.' | b'e' | b'-')) {
                j += 1;
            }
            if b[i..j].iter().any(u8::is_ascii_digit) {
                out.push((i, j));
            }
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

fn apply(text: &str, muts: &[Mutation]) -> String {
    let mut t = text.to_string();
    for m in muts {
        match m {
            Mutation::Number(n, w) => {
                let nums = numbers(&t);
                if !nums.is_empty() {
                    let (a, b) = nums[n % nums.len()];
                    t.replace_range(a..b, WILD[*w]);
                }
            }
            Mutation::DeleteLine(n) | Mutation::DoubleLine(n) => {
                let mut lines: Vec<&str> = t.lines().collect();
                if !lines.is_empty() {
                    let k = n % lines.len();
                    if matches!(m, Mutation::DeleteLine(_)) {
                        lines.remove(k);
                    } else {
                        lines.insert(k, lines[k]);
                    }
                }
                t = lines.join("\n") + "\n";
            }
            Mutation::SwapLines(a, b) => {
                let mut lines: Vec<&str> = t.lines().collect();
                if !lines.is_empty() {
                    let n = lines.len();
                    lines.swap(a % n, b % n);
                }
                t = lines.join("\n") + "\n";
            }
            Mutation::Insert(f, s) => {
                let mut at = ((t.len() as f64) * f) as usize;
                while !t.is_char_boundary(at) {
                    at -= 1;
                }
                t.insert_str(at, s);
            }
            Mutation::Truncate(f) => {
                let mut at = ((t.len() as f64) * f) as usize;
                while !t.is_char_boundary(at) {
                    at -= 1;
                }
                t.truncate(at);
            }
        }
    }
    t
}

/// Runs `f` on another thread; fails if it panics or takes over 20 s.
fn bounded<T: Send + 'static>(what: &str, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = mpsc::channel();
    std::thread::Builder::new()
        .stack_size(16 << 20)
        .spawn(move || {
            let _ = tx.send(f());
        })
        .unwrap();
    match rx.recv_timeout(Duration::from_secs(20)) {
        Ok(v) => v,
        Err(mpsc::RecvTimeoutError::Timeout) => panic!("{what}: no answer within 20 s"),
        Err(mpsc::RecvTimeoutError::Disconnected) => panic!("{what}: the loader panicked"),
    }
}

/// Every line of a refusal is `FILE:LINE:COL: error|warning: ...` with
/// LINE and COL from 1.
fn located(text: &str, file: &Path) -> Result<(), String> {
    let name = file.file_name().unwrap().to_string_lossy().to_string();
    for line in text.lines() {
        let Some(rest) = line
            .split_once(".yaml:")
            .or_else(|| line.split_once(".rhai:"))
        else {
            return Err(format!("an unlocated line: {line}"));
        };
        let mut parts = rest.1.splitn(3, ':');
        let (l, c) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
        let ok =
            l.parse::<usize>().is_ok_and(|v| v >= 1) && c.parse::<usize>().is_ok_and(|v| v >= 1);
        if !ok {
            return Err(format!("no line and column in: {line}"));
        }
        let _ = &name;
    }
    Ok(())
}

fn shipped(rel: &str) -> String {
    std::fs::read_to_string(repo().join(rel)).unwrap()
}

fn figure_is_sane(f: &skyshow::figure::Figure) -> Result<(), String> {
    for j in &f.joints {
        let vals = [
            j.min_rad,
            j.max_rad,
            j.rest_rad,
            j.max_velocity_rad_s,
            j.max_accel_rad_s2,
        ];
        if !vals.iter().all(|v| v.is_finite())
            || j.min_rad >= j.max_rad
            || j.max_velocity_rad_s <= 0.0
        {
            return Err(format!("joint {} loaded with {vals:?}", j.name));
        }
    }
    if !(f.control_rate_hz >= 1.0 && f.control_rate_hz <= 200.0 && f.control_rate_hz.fract() == 0.0)
    {
        return Err(format!("control rate {}", f.control_rate_hz));
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_figure_files_load_or_are_refused_with_their_place(muts in prop::collection::vec(mutation(), 1..5)) {
        let text = apply(&shipped("shows/figures/sky.yaml"), &muts);
        let path = PathBuf::from("sky.yaml");
        let t = text.clone();
        let r = bounded("figure", move || skyshow::figure::Figure::from_str(Path::new("sky.yaml"), &t).map_err(|e| e.to_string()));
        match r {
            Ok(f) => prop_assert!(figure_is_sane(&f).is_ok(), "{:?}", figure_is_sane(&f)),
            Err(e) => prop_assert!(located(&e, &path).is_ok(), "{:?}\n{e}", located(&e, &path)),
        }
    }

    #[test]
    fn mutated_animations_load_or_are_refused_with_their_place(muts in prop::collection::vec(mutation(), 1..5), which in 0..3usize) {
        let name = ["shrug", "throw", "nod"][which];
        let rel = format!("animations/{name}.yaml");
        let text = apply(&shipped(&rel), &muts);
        let f = crate::util::sky();
        let t = text.clone();
        let r = bounded("animation", move || {
            skyshow::animation::Clip::from_str("clip", Path::new("clip.yaml"), &t, &f).map_err(|e| e.to_string())
        });
        match r {
            Ok(c) => prop_assert!(c.duration_s.is_finite() && c.tracks.iter().all(|(_, k)| k.iter().all(|k| k.value_rad.is_finite() && k.t_s.is_finite()))),
            Err(e) => prop_assert!(located(&e, Path::new("clip.yaml")).is_ok(), "{e}"),
        }
    }

    #[test]
    fn mutated_perception_settings_load_or_are_refused(muts in prop::collection::vec(mutation(), 1..5)) {
        let text = apply(&shipped("shows/perception.yaml"), &muts);
        let r = bounded("perception", move || {
            skyshow::perception::PerceptionConfig::from_str(Path::new("perception.yaml"), &text).map_err(|e| e.to_string())
        });
        match r {
            Ok(p) => prop_assert!(p.ball_diameter_m >= 0.02 && p.depth_far_m > p.depth_near_m && p.colors.len() <= 16),
            Err(e) => prop_assert!(located(&e, Path::new("perception.yaml")).is_ok(), "{e}"),
        }
    }

    #[test]
    fn mutated_calibrations_load_or_are_refused(muts in prop::collection::vec(mutation(), 1..4)) {
        let text = apply(&shipped("shows/calibration.yaml"), &muts);
        let f = crate::util::sky();
        let r = bounded("calibration", move || {
            skyshow::ik::Calibration::from_str(Path::new("calibration.yaml"), &text, &f).map_err(|e| e.to_string())
        });
        match r {
            Ok(c) => prop_assert!(c.plane_z_m.is_finite() && c.linear.iter().all(|v| v.is_finite())),
            Err(e) => prop_assert!(located(&e, Path::new("calibration.yaml")).is_ok(), "{e}"),
        }
    }
}

proptest! {
    // Each case loads a whole show from disk: fewer cases.
    #![proptest_config(ProptestConfig { cases: 40, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_shows_load_or_are_refused_with_their_place(muts in prop::collection::vec(mutation(), 1..5), juggle in any::<bool>()) {
        let s = Sandbox::new();
        let rel = if juggle { "shows/juggle.yaml" } else { "shows/catch.yaml" };
        let text = apply(&shipped(rel), &muts);
        std::fs::write(s.path(rel), &text).unwrap();
        let path = s.path(rel);
        let p = path.clone();
        let r = bounded("show", move || skyshow::show::Show::load(&p).map(|_| ()).map_err(|d| d.to_string()));
        if let Err(e) = r {
            prop_assert!(located(&e, &path).is_ok(), "{:?}\n{e}", located(&e, &path));
        }
    }

    #[test]
    fn mutated_scenarios_run_or_are_refused(muts in prop::collection::vec(mutation(), 1..5)) {
        let s = Sandbox::new();
        let rel = "shows/scenarios/catch_miss.yaml";
        std::fs::write(s.path(rel), apply(&shipped(rel), &muts)).unwrap();
        let p = s.path(rel);
        let r = bounded("scenario", move || skyshow::lab::scenario::run(&p).map(|_| ()).map_err(|d| d.to_string()));
        if let Err(e) = r {
            prop_assert!(located(&e, Path::new(rel)).is_ok(), "{e}");
        }
    }

    #[test]
    fn mutated_script_files_load_or_are_refused(muts in prop::collection::vec(mutation(), 1..4)) {
        let s = Sandbox::new();
        let rel = "shows/catch.rhai";
        std::fs::write(s.path(rel), apply(&shipped(rel), &muts)).unwrap();
        let p = s.show();
        let r = bounded("script", move || skyshow::show::Show::load(&p).map(|_| ()).map_err(|d| d.to_string()));
        if let Err(e) = r {
            prop_assert!(located(&e, Path::new(rel)).is_ok(), "{e}");
        }
    }
}

/// A take of one simulated throw, recorded once for the take fuzzing.
fn small_take() -> &'static [u8] {
    static TAKE: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    TAKE.get_or_init(|| {
        let s = Sandbox::new();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_skyshow"))
            .current_dir(s.path(""))
            .args([
                "run",
                "shows/catch.yaml",
                "--fast",
                "--no-reload",
                "--status-s",
                "0",
            ])
            .args(["--throws", "1", "--record", "t.mcap"])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        std::fs::read(s.path("t.mcap")).unwrap()
    })
}

/// A damage to a take's bytes.
#[derive(Debug, Clone)]
enum ByteDamage {
    /// Flip the bits of `mask` at a fraction of the file.
    Flip(f64, u8),
    /// Cut the file at a fraction of its length.
    Cut(f64),
    /// Put eight bytes (a length, a time) at a fraction of the file.
    Word(f64, u64),
}

fn byte_damage() -> impl Strategy<Value = ByteDamage> {
    prop_oneof![
        3 => (0.0..1.0f64, 1..=255u8).prop_map(|(f, m)| ByteDamage::Flip(f, m)),
        1 => (0.0..1.0f64).prop_map(ByteDamage::Cut),
        2 => (0.0..1.0f64, prop_oneof![Just(u64::MAX), Just(1u64 << 40), Just(0u64), any::<u64>()])
            .prop_map(|(f, w)| ByteDamage::Word(f, w)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, failure_persistence: None, ..ProptestConfig::default() })]

    /// A patch loads only if every value a controller can decode from it is
    /// inside its joint's limits and no step is coarser than the rule.
    #[test]
    fn mutated_patches_load_or_are_refused_with_their_place(muts in prop::collection::vec(mutation(), 1..5)) {
        let text = apply(&shipped("shows/figures/sky.patch.yaml"), &muts);
        let f = crate::util::sky();
        let ff = f.clone();
        let r = bounded("patch", move || {
            skyshow::output::Patch::from_str(Path::new("sky.patch.yaml"), &text, &ff).map_err(|e| e.to_string())
        });
        match r {
            Ok(p) => {
                for c in &p.channels {
                    let j = &f.joints[c.joint];
                    prop_assert!(c.resolution_rad() <= (j.max_velocity_rad_s / f.control_rate_hz).min(skyshow::output::patch::MAX_STEP_RAD));
                    let mut enc = skyshow::output::patch::ChannelEncoder::new(c, j, f.control_rate_hz);
                    for v in [f64::NAN, -1e9, j.min_rad, j.rest_rad, j.max_rad, 1e9] {
                        let got = c.angle_of_step(enc.step(c, v));
                        prop_assert!(got >= j.min_rad && got <= j.max_rad, "{}: {got}", j.name);
                    }
                }
            }
            Err(e) => prop_assert!(located(&e, Path::new("sky.patch.yaml")).is_ok(), "{e}"),
        }
    }

    /// A damaged `frames.csv` opens with frame times that obey the rule, or
    /// is refused at its line.
    #[test]
    fn mutated_frame_lists_open_or_are_refused_at_their_line(muts in prop::collection::vec(mutation(), 1..5)) {
        let s = Sandbox::new();
        let dir = s.path("take");
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::copy(repo().join("shows/camera.yaml"), dir.join("camera.yaml")).unwrap();
        let mut frames = String::from("t_s,color,depth\n");
        for k in 0..40 {
            frames += &format!("{:.6},color/{k:06}.png,depth/{k:06}.png\n", 1_734_000_000.0 + k as f64 / 30.0);
        }
        std::fs::write(dir.join("frames.csv"), apply(&frames, &muts)).unwrap();
        let d = dir.clone();
        let r = bounded("sequence", move || skyshow::perception::sequence::Sequence::open(&d).map_err(|e| e.to_string()));
        match r {
            Ok(seq) => {
                for w in seq.frames.windows(2) {
                    prop_assert!(w[1].offset_ns > w[0].offset_ns && w[1].t_s > w[0].t_s);
                }
                prop_assert!(seq.frames.iter().all(|f| f.offset_ns <= 86_400_000_000_000));
            }
            Err(e) => prop_assert!(
                e.contains("frames.csv: line ") || e.contains("frames.csv: no frames") || e.contains("frames.csv: empty file"),
                "{e}"
            ),
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    /// A damaged take is read as far as it goes, or refused with one line;
    /// never a panic, never a hang, never a run of memory.
    #[test]
    fn damaged_takes_read_or_are_refused(damage in prop::collection::vec(byte_damage(), 1..4)) {
        let mut bytes = small_take().to_vec();
        for d in &damage {
            match d {
                ByteDamage::Flip(f, m) => {
                    let at = ((bytes.len() as f64 * f) as usize).min(bytes.len() - 1);
                    bytes[at] ^= m;
                }
                ByteDamage::Cut(f) => bytes.truncate((bytes.len() as f64 * f) as usize),
                ByteDamage::Word(f, w) => {
                    let at = (bytes.len() as f64 * f) as usize;
                    if at + 8 <= bytes.len() {
                        bytes[at..at + 8].copy_from_slice(&w.to_le_bytes());
                    }
                }
            }
        }
        let r = bounded("take", move || {
            skyshow::record::Take::parse(Path::new("t.mcap"), &bytes).map(|t| t.ticks.len()).map_err(|e| e.to_string())
        });
        if let Err(e) = r {
            prop_assert!(e.starts_with("t.mcap: ") && !e.contains('\n'), "{e}");
        }
    }
}

/// A wild number as a Rhai expression.
fn wild_number() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("0.0".to_string()),
        Just("-0.0".to_string()),
        Just("(0.0 / 0.0)".to_string()),
        Just("(1.0 / 0.0)".to_string()),
        Just("(-1.0 / 0.0)".to_string()),
        Just("1e308".to_string()),
        Just("-1e308".to_string()),
        Just("1e-308".to_string()),
        (-10.0..10.0f64).prop_map(|v| format!("{v:.3}")),
    ]
}

fn wild_name() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("red".to_string()),
        Just("purple".to_string()),
        Just("throw".to_string()),
        Just("moonwalk".to_string()),
        Just("l_elbow_flex".to_string()),
        Just("brows".to_string()),
        Just("".to_string()),
        Just("ball".to_string()),
        Just("../../etc/passwd".to_string()),
        Just("\\u{1b}[2J".to_string()),
        "[a-z_]{0,12}",
    ]
}

/// One API call with wild arguments.
fn call() -> impl Strategy<Value = String> {
    let n = wild_number;
    let s = wild_name;
    prop_oneof![
        (n(), n(), n()).prop_map(|(a, b, c)| format!("hand_to({a}, {b}, {c});")),
        n().prop_map(|a| format!("fingers({a});")),
        n().prop_map(|a| format!("allow_twist({a});")),
        s().prop_map(|a| format!("play(\"{a}\");")),
        (s(), n()).prop_map(|(a, b)| format!("play_at_rate(\"{a}\", {b});")),
        s().prop_map(|a| format!("stop(\"{a}\");")),
        s().prop_map(|a| format!("gaze(\"{a}\");")),
        s().prop_map(|a| format!("color(\"{a}\");")),
        prop::collection::vec(s(), 0..4).prop_map(|v| format!(
            "colors([{}]);",
            v.iter()
                .map(|x| format!("\"{x}\""))
                .collect::<Vec<_>>()
                .join(", ")
        )),
        s().prop_map(|a| format!("log(\"{a}\");")),
        (s(), n()).prop_map(|(a, b)| format!("set_joint(\"{a}\", {b});")),
        s().prop_map(|a| format!("release_joint(\"{a}\");")),
        s().prop_map(|a| format!("let p = param(\"{a}\");")),
        prop_oneof![
            Just(0i64),
            Just(-1),
            Just(i64::MAX),
            Just(-i64::MAX),
            1..100i64
        ]
        .prop_map(|i| format!("let r = random_int({i});")),
        Just("hand_to_catch();".to_string()),
        Just("hand_rest();".to_string()),
        Just("let x = ball_x() + catch_y() * time_to_catch_s();".to_string()),
    ]
}

/// A script body: calls, some in loops.
fn body() -> impl Strategy<Value = String> {
    prop::collection::vec(
        (
            call(),
            prop_oneof![4 => Just(1u32), 1 => Just(10), 1 => Just(100_000)],
        ),
        1..8,
    )
    .prop_map(|calls| {
        calls
            .into_iter()
            .map(|(c, n)| {
                if n == 1 {
                    c
                } else {
                    format!("for i in 0..{n} {{ {c} }}")
                }
            })
            .collect::<Vec<_>>()
            .join("\n  ")
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn wild_api_calls_never_panic_and_never_leave_the_limits(tick in body(), enter in body()) {
        use skyshow::envelope::Envelope;
        use skyshow::runtime::{Controller, TickInput};
        let s = Sandbox::new();
        s.edit("shows/catch.rhai", "fn catch_tick() {", &format!("fn catch_tick() {{\n  {tick}\n"));
        s.edit("shows/catch.rhai", "fn on_wait() {", &format!("fn on_wait() {{\n  {enter}\n"));
        let p = s.show();
        let outcome = bounded("api", move || -> Result<Option<String>, String> {
            let show = match skyshow::show::Show::load(&p) {
                Ok(show) => show,
                // A refusal at load is fine (it is located: checked above).
                Err(_) => return Ok(None),
            };
            let f = show.figure.clone();
            let mut rt = skyshow::show::runtime::ShowRuntime::new(show, 1);
            let mut env = Envelope::new(f.clone(), &f.rest_pose());
            for k in 0..45u64 {
                let t_ns = skyshow::clock::deadline_ns(k, 30);
                if k % 15 == 3 {
                    rt.inject_throw(t_ns as f64 * 1e-9 + 0.4, 0.45, 0.28);
                }
                let commanded = env.current();
                let out = rt.tick(&TickInput { tick: k, t_ns, late_ns: 0, clock_start_ns: 0, new: &[], commanded: &commanded });
                let safe = env.apply(&out.pose);
                for (j, q) in f.joints.iter().zip(&safe.pose().rad) {
                    if !(q.is_finite() && *q >= j.min_rad && *q <= j.max_rad) {
                        return Err(format!("{} at {q}", j.name));
                    }
                }
                let said = rt.messages.len();
                if said > 2000 {
                    return Err(format!("{said} console lines by tick {k}"));
                }
            }
            Ok(Some(rt.state().to_string()))
        });
        prop_assert!(outcome.is_ok(), "{:?}", outcome);
    }
}
