//! Every run is a take: what it holds (read back by the Python `mcap`
//! reader, an independent implementation), replay against its own show
//! (bit for bit) and an edited one, a killed run, broken takes, a full disk
//! and the live Foxglove stream.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::Duration;

use crate::util::Sandbox;

fn skyshow(dir: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_skyshow"));
    c.current_dir(dir);
    c
}

fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// A simulated run of `throws` throws, as fast as the CPU allows, recorded.
fn record(sandbox: &Sandbox, take: &str, throws: &str) -> Output {
    skyshow(&sandbox.path(""))
        .args(["run", "shows/catch.yaml", "--fast", "--no-reload"])
        .args(["--status-s", "0", "--throws", throws, "--record", take])
        .output()
        .unwrap()
}

/// The catch show with the recorded camera sequence of `cameras::take`,
/// as fast as the CPU allows, recorded to `camera.mcap`; the sequence.
fn record_camera_take(sandbox: &Sandbox) -> &'static Path {
    let camera = crate::cameras::take();
    let out = skyshow(&sandbox.path(""))
        .args(["run", "shows/catch.yaml", "--fast", "--no-reload"])
        .args(["--status-s", "0", "--camera"])
        .arg(format!("recording:{}", camera.display()))
        .args(["--output", "log:setpoints.jsonl", "--record", "camera.mcap"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    camera
}

fn replay(sandbox: &Sandbox, args: &[&str]) -> Output {
    skyshow(&sandbox.path(""))
        .args(["replay", "--fast", "--quiet"])
        .args(args)
        .output()
        .unwrap()
}

/// Waits (at most a minute) until a run's take has its first bytes.
fn wait_for_data(take: &Path) {
    let mut waited = Duration::ZERO;
    while std::fs::metadata(take).map_or(0, |m| m.len()) == 0 && waited < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(100));
        waited += Duration::from_millis(100);
    }
}

/// The Python reader's summary of a take.
fn python_summary(take: &Path, stream: bool) -> serde_json::Value {
    let mut c = Command::new("python3");
    c.arg(crate::util::repo().join("tests/python/read_take.py"))
        .arg(take);
    if stream {
        c.arg("--stream");
    }
    let out = c
        .output()
        .expect("python3 with mcap and mcap-protobuf-support (.ci/test installs them)");
    assert!(out.status.success(), "{}", text(&out));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn a_take_holds_the_run_in_foxglove_schemas_with_its_files() {
    let sandbox = Sandbox::new();
    let out = record(&sandbox, "takes/two.mcap", "2");
    assert!(out.status.success(), "{}", text(&out));
    assert!(text(&out).contains("recorded "), "{}", text(&out));
    let take = sandbox.path("takes/two.mcap");
    for stream in [false, true] {
        let s = python_summary(&take, stream);
        assert_eq!(s["profile"], "skyshow");
        assert_eq!(s["ended"], "cleanly", "{s}");
        let run = &s["metadata"]["skyshow.run"];
        assert_eq!(run["seed"], "1");
        assert_eq!(run["figure"], "Sky");
        assert!(run["command"].as_str().unwrap().contains("--throws 2"));
        let files: Vec<&str> = s["attachments"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| a.as_str().unwrap())
            .collect();
        for f in [
            "shows/catch.yaml",
            "shows/catch.rhai",
            "shows/figures/sky.yaml",
            "shows/calibration.yaml",
            "shows/camera.yaml",
            "animations/shrug.yaml",
        ] {
            assert!(files.iter().any(|a| a.ends_with(f)), "{f} in {files:?}");
        }
        let topics = &s["topics"];
        for (topic, schema) in [
            ("/joints/desired", "foxglove.JointStates"),
            ("/joints/safe", "foxglove.JointStates"),
            ("/joints/held_back", "foxglove.JointStates"),
            ("/scene", "foxglove.SceneUpdate"),
            ("/tf", "foxglove.FrameTransform"),
            ("/log", "foxglove.Log"),
            ("/skyshow/ticks", "skyshow.TickRecord"),
            ("/skyshow/observations", "skyshow.ObservationRecord"),
            ("/skyshow/transitions", "skyshow.TransitionRecord"),
            ("/joints/clamped", "skyshow.ClampRecord"),
        ] {
            assert_eq!(topics[topic]["schema"], schema, "{topic}: {s}");
        }
        let count = |t: &str| topics[t]["count"].as_u64().unwrap();
        // Two throws 4 s apart: about 8 s of ticks at 30 Hz, a frame each.
        assert!(count("/skyshow/ticks") > 200, "{s}");
        assert!(count("/joints/safe") >= count("/skyshow/ticks"));
        assert_eq!(count("/joints/desired"), count("/skyshow/ticks"));
        assert!(count("/skyshow/observations") > 200);
        assert!(count("/sim/truth") > 200);
        // The palm's frame each tick, the camera's each second.
        assert!(count("/tf") >= count("/joints/safe"), "{s}");
        assert!(count("/skyshow/transitions") >= 8, "{s}");
        if stream {
            let safe = &topics["/joints/safe"]["first"]["joints"];
            assert_eq!(safe.as_array().unwrap().len(), 39, "{safe}");
            let t = &topics["/skyshow/transitions"]["first"];
            assert!(
                t["at"].as_str().unwrap().contains("shows/catch.yaml:"),
                "{t}"
            );
        }
    }
}

#[test]
fn a_take_replays_bit_for_bit_and_an_edit_shows_where_it_first_differs() {
    let sandbox = Sandbox::new();
    assert!(record(&sandbox, "take.mcap", "2").status.success());
    let out = replay(&sandbox, &["take.mcap"]);
    let said = text(&out);
    assert!(out.status.success(), "{said}");
    assert!(
        said.contains("the same as the take:") && said.contains("bit for bit"),
        "{said}"
    );
    assert!(!said.contains("differ from the ones on disk"), "{said}");

    // A longer settle: the first decision it changes is the one named.
    sandbox.edit("shows/catch.yaml", "settle_s: 0.25", "settle_s: 0.6");
    let out = replay(&sandbox, &["take.mcap"]);
    let said = text(&out);
    assert!(
        said.contains("catch.yaml (changed since the take)"),
        "{said}"
    );
    assert!(
        said.contains("the same as the take:"),
        "the take's own files: {said}"
    );
    let out = replay(&sandbox, &["take.mcap", "--show", "shows/catch.yaml"]);
    let said = text(&out);
    assert!(out.status.success(), "{said}");
    let line = said
        .lines()
        .find(|l| l.starts_with("skyshow replay: first divergence: "))
        .unwrap_or_else(|| panic!("{said}"));
    assert!(
        line.contains(
            "settle -> to_throw (after 0.25 s) recorded, settle -> to_throw (after 0.6 s) at"
        ),
        "{line}"
    );
    assert!(said.contains("first setpoint divergence: "), "{said}");
}

#[test]
fn a_take_from_a_recorded_camera_replays_bit_for_bit() {
    let sandbox = Sandbox::new();
    record_camera_take(&sandbox);
    let out = replay(&sandbox, &["camera.mcap"]);
    let said = text(&out);
    assert!(said.contains("the same as the take:"), "{said}");
    // The show saw the throw: the take is not an empty one.
    let s = python_summary(&sandbox.path("camera.mcap"), false);
    assert!(
        s["topics"]["/skyshow/transitions"]["count"]
            .as_u64()
            .unwrap()
            >= 2,
        "{s}"
    );
    assert!(
        s["topics"]
            .get("/sim/truth")
            .is_none_or(|t| t["count"] == 0),
        "no truth from a camera: {s}"
    );
}

#[test]
fn a_killed_run_leaves_a_take_that_reads_to_its_last_second() {
    let sandbox = Sandbox::new();
    let console = std::fs::File::create(sandbox.path("console.txt")).unwrap();
    let mut child = skyshow(&sandbox.path(""))
        .args(["run", "shows/catch.yaml", "--no-reload", "--status-s", "0"])
        .args(["--record", "killed.mcap"])
        .stdout(console.try_clone().unwrap())
        .stderr(console)
        .spawn()
        .unwrap();
    // Wait until the take has data, then give it about 3 s of run.
    let take = sandbox.path("killed.mcap");
    wait_for_data(&take);
    std::thread::sleep(Duration::from_millis(3500));
    child.kill().unwrap(); // SIGKILL: nothing runs after it
    child.wait().unwrap();

    let s = python_summary(&take, true);
    let said = std::fs::read_to_string(sandbox.path("console.txt")).unwrap_or_default();
    assert_ne!(
        s["ended"], "cleanly",
        "a killed take has no footer; the run said:\n{said}"
    );
    let ticks = s["topics"]["/skyshow/ticks"]["count"].as_u64().unwrap_or(0);
    // At least the first two flushed seconds (30 ticks each).
    assert!(ticks >= 60, "{ticks} ticks readable: {s}");

    let out = replay(&sandbox, &["killed.mcap"]);
    let said = text(&out);
    assert!(out.status.success(), "{said}");
    assert!(
        said.contains("it was not closed") || said.contains("ends early"),
        "{said}"
    );
    assert!(
        said.contains("the same as the take as far as it goes:"),
        "{said}"
    );
}

#[test]
fn broken_takes_are_refused_with_the_file_and_the_reason() {
    let sandbox = Sandbox::new();
    assert!(record(&sandbox, "good.mcap", "1").status.success());
    let good = std::fs::read(sandbox.path("good.mcap")).unwrap();
    std::fs::write(sandbox.path("empty.mcap"), b"").unwrap();
    std::fs::write(sandbox.path("text.mcap"), b"not a take at all\n").unwrap();
    std::fs::write(sandbox.path("cut.mcap"), &good[..12]).unwrap();
    let mut garbled = good.clone();
    for b in &mut garbled[8..400] {
        *b ^= 0x5a;
    }
    std::fs::write(sandbox.path("garbled.mcap"), &garbled).unwrap();
    // Another program's MCAP: a header with its own profile, then the end.
    let mut foreign = b"\x89MCAP0\r\n".to_vec();
    let profile = b"ros2";
    let library = b"other";
    let body_len = 4 + profile.len() + 4 + library.len();
    foreign.push(0x01);
    foreign.extend_from_slice(&(body_len as u64).to_le_bytes());
    foreign.extend_from_slice(&(profile.len() as u32).to_le_bytes());
    foreign.extend_from_slice(profile);
    foreign.extend_from_slice(&(library.len() as u32).to_le_bytes());
    foreign.extend_from_slice(library);
    std::fs::write(sandbox.path("foreign.mcap"), &foreign).unwrap();
    for (file, words) in [
        ("missing.mcap", "cannot read the take"),
        ("empty.mcap", "not an MCAP file"),
        ("text.mcap", "not an MCAP file"),
        ("cut.mcap", "damaged"),
        ("garbled.mcap", "damaged"),
        ("foreign.mcap", "not a skyshow take (its profile is `ros2`)"),
    ] {
        let out = replay(&sandbox, &[file]);
        let said = text(&out);
        assert_eq!(out.status.code(), Some(1), "{file}: {said}");
        assert!(
            said.contains(file) && said.contains(words),
            "{file}: {said}"
        );
        assert!(!said.contains("panicked"), "{file}: {said}");
    }
}

/// A take's top-level records: (opcode, body), between its two magics.
fn records_of(take: &[u8]) -> Vec<(u8, Vec<u8>)> {
    let mut out = Vec::new();
    let mut at = 8;
    while at + 9 <= take.len() - 8 {
        let op = take[at];
        let len = u64::from_le_bytes(take[at + 1..at + 9].try_into().unwrap()) as usize;
        out.push((op, take[at + 9..at + 9 + len].to_vec()));
        at += 9 + len;
    }
    out
}

/// A take from top-level records.
fn take_of(records: &[(u8, Vec<u8>)]) -> Vec<u8> {
    let mut out = b"\x89MCAP0\r\n".to_vec();
    for (op, body) in records {
        out.push(*op);
        out.extend_from_slice(&(body.len() as u64).to_le_bytes());
        out.extend_from_slice(body);
    }
    out.extend_from_slice(b"\x89MCAP0\r\n");
    out
}

/// MCAP's length-prefixed string, read at `at`; the string and what follows.
fn mcap_str(b: &[u8], at: usize) -> (String, usize) {
    let n = u32::from_le_bytes(b[at..at + 4].try_into().unwrap()) as usize;
    (
        String::from_utf8_lossy(&b[at + 4..at + 4 + n]).into_owned(),
        at + 4 + n,
    )
}

fn put_str(out: &mut Vec<u8>, s: &str) {
    out.extend_from_slice(&(s.len() as u32).to_le_bytes());
    out.extend_from_slice(s.as_bytes());
}

const OP_ATTACHMENT: u8 = 0x09;
const OP_METADATA: u8 = 0x0c;
const OP_DATA_END: u8 = 0x0f;

/// A metadata record's name and map.
fn metadata_of(body: &[u8]) -> (String, Vec<(String, String)>) {
    let (name, at) = mcap_str(body, 0);
    let len = u32::from_le_bytes(body[at..at + 4].try_into().unwrap()) as usize;
    let mut map = Vec::new();
    let mut k = at + 4;
    while k < at + 4 + len {
        let (key, next) = mcap_str(body, k);
        let (value, next) = mcap_str(body, next);
        map.push((key, value));
        k = next;
    }
    (name, map)
}

fn metadata_body(name: &str, map: &[(String, String)]) -> Vec<u8> {
    let mut entries = Vec::new();
    for (k, v) in map {
        put_str(&mut entries, k);
        put_str(&mut entries, v);
    }
    let mut out = Vec::new();
    put_str(&mut out, name);
    out.extend_from_slice(&(entries.len() as u32).to_le_bytes());
    out.extend_from_slice(&entries);
    out
}

fn attachment_body(log_time: u64, name: &str, data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(&log_time.to_le_bytes());
    out.extend_from_slice(&log_time.to_le_bytes());
    put_str(&mut out, name);
    put_str(&mut out, "text/plain");
    out.extend_from_slice(&(data.len() as u64).to_le_bytes());
    out.extend_from_slice(data);
    out.extend_from_slice(&0u32.to_le_bytes());
    out
}

#[test]
fn a_take_reads_the_same_whatever_the_order_of_its_records() {
    // Before: a valid take with its metadata after the attachments failed
    // with "cannot read the figure file ... in the files the take carries";
    // an unparsable start time was taken as 0.
    let sandbox = Sandbox::new();
    assert!(record(&sandbox, "good.mcap", "1").status.success());
    let good = std::fs::read(sandbox.path("good.mcap")).unwrap();
    let records = records_of(&good);
    let meta = records
        .iter()
        .position(|(op, b)| *op == OP_METADATA && metadata_of(b).0 == "skyshow.run")
        .expect("the run's metadata");
    let mut moved = records.clone();
    let m = moved.remove(meta);
    let end = moved.iter().position(|(op, _)| *op == OP_DATA_END).unwrap();
    assert!(
        moved[..end]
            .iter()
            .rposition(|(op, _)| *op == OP_ATTACHMENT)
            .unwrap()
            > meta,
        "the metadata now comes after the attachments"
    );
    moved.insert(end, m.clone());
    std::fs::write(sandbox.path("moved.mcap"), take_of(&moved)).unwrap();
    let out = replay(&sandbox, &["moved.mcap"]);
    assert!(out.status.success(), "{}", text(&out));
    assert!(
        text(&out).contains("the same as the take"),
        "{}",
        text(&out)
    );

    // An unparsable start time is said, not taken as 0.
    let (name, mut map) = metadata_of(&m.1);
    for (k, v) in &mut map {
        if k == "start_unix_ns" {
            *v = "soon\u{1b}[2J".into();
        }
    }
    let mut bad = records.clone();
    bad[meta] = (OP_METADATA, metadata_body(&name, &map));
    std::fs::write(sandbox.path("start.mcap"), take_of(&bad)).unwrap();
    let out = replay(&sandbox, &["start.mcap"]);
    let said = text(&out);
    assert_eq!(out.status.code(), Some(1), "{said}");
    assert!(
        said.contains("its `start_unix_ns` `soon\\u{1b}[2J` is not a time in nanoseconds"),
        "{said}"
    );
}

#[test]
fn names_from_a_take_never_reach_the_terminal_raw() {
    // Before: an attachment's name went to the console with its ESC, BEL
    // and NUL.
    let sandbox = Sandbox::new();
    assert!(record(&sandbox, "good.mcap", "1").status.success());
    let good = std::fs::read(sandbox.path("good.mcap")).unwrap();
    let mut records = records_of(&good);
    let first = records
        .iter()
        .position(|(op, _)| *op == OP_ATTACHMENT)
        .unwrap();
    let log_time = u64::from_le_bytes(records[first].1[..8].try_into().unwrap());
    records.insert(
        first,
        (
            OP_ATTACHMENT,
            attachment_body(log_time, "/tmp/evil\u{1b}]0;pwned\u{7}\u{0}.yaml", b"x"),
        ),
    );
    std::fs::write(sandbox.path("evil.mcap"), take_of(&records)).unwrap();
    let out = replay(&sandbox, &["evil.mcap"]);
    let said = text(&out);
    assert!(
        !said.contains(['\u{1b}', '\u{7}', '\u{0}']),
        "raw control characters: {said:?}"
    );
    assert!(
        said.contains("/tmp/evil\\u{1b}]0;pwned\\u{7}\\u{0}.yaml (not on disk)"),
        "{said}"
    );
}

fn channel_body(id: u16, topic: &str) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(&id.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    put_str(&mut out, topic);
    put_str(&mut out, "json");
    out.extend_from_slice(&0u32.to_le_bytes());
    out
}

fn message_body(channel: u16, log_time: u64, data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(&channel.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes());
    out.extend_from_slice(&log_time.to_le_bytes());
    out.extend_from_slice(&log_time.to_le_bytes());
    out.extend_from_slice(data);
    out
}

#[test]
fn crafted_takes_are_refused_before_they_cost_memory_or_time() {
    // Before: a 1.3 MB take whose chunk unpacked to a 100 MB truth record
    // took 3.85 GB to replay; 200 000 one-byte attachments took minutes
    // and ignored Ctrl-C; an attachment named /proc/kmsg hung replay; a
    // missing or absurd start time, two run records and messages before
    // their channel gave misleading messages or silently nothing.
    let sandbox = Sandbox::new();
    assert!(record(&sandbox, "good.mcap", "1").status.success());
    let good = std::fs::read(sandbox.path("good.mcap")).unwrap();
    let records = records_of(&good);
    let end = records
        .iter()
        .position(|(op, _)| *op == OP_DATA_END)
        .unwrap();
    let meta = records
        .iter()
        .position(|(op, b)| *op == OP_METADATA && metadata_of(b).0 == "skyshow.run")
        .unwrap();
    let (name, map) = metadata_of(&records[meta].1);
    let start: u64 = map
        .iter()
        .find(|(k, _)| k == "start_unix_ns")
        .unwrap()
        .1
        .parse()
        .unwrap();
    let with = |extra: Vec<(u8, Vec<u8>)>| {
        let mut r = records.clone();
        for (k, x) in extra.into_iter().enumerate() {
            r.insert(end + k, x);
        }
        take_of(&r)
    };
    type Edit<'a> = &'a dyn Fn(&mut Vec<(String, String)>);
    let with_run = |edit: Edit| {
        let mut r = records.clone();
        let mut m = map.clone();
        edit(&mut m);
        r[meta] = (OP_METADATA, metadata_body(&name, &m));
        take_of(&r)
    };
    let big = format!("[{}0]", "0,".repeat(1 << 20)).into_bytes();
    let mut many = Vec::new();
    for k in 0..10_001u64 {
        many.push((
            OP_ATTACHMENT,
            attachment_body(start + k, &format!("/x/{k}"), b"x"),
        ));
    }
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "big.mcap",
            with(vec![
                (0x04, channel_body(999, "/sim/truth")),
                (0x05, message_body(999, start + 1, &big)),
            ]),
            "bytes, more than a record of it can be",
        ),
        ("many.mcap", with(many), "it carries more than 10000 files"),
        (
            "orphan.mcap",
            with(vec![(0x05, message_body(4321, start + 1, b"{}"))]),
            "1 of its messages name a channel it has not described before them",
        ),
        (
            "two_runs.mcap",
            with(vec![records[meta].clone()]),
            "it has 2 `skyshow.run` records",
        ),
        (
            "no_start.mcap",
            with_run(&|m| m.retain(|(k, _)| k != "start_unix_ns")),
            "has no `start_unix_ns`",
        ),
        (
            "far_start.mcap",
            with_run(&|m| {
                for (k, v) in m.iter_mut() {
                    if k == "start_unix_ns" {
                        *v = u64::MAX.to_string();
                    }
                }
            }),
            "between the years 2000 and 2300",
        ),
    ];
    for (file, bytes, words) in cases {
        std::fs::write(sandbox.path(file), bytes).unwrap();
        let started = std::time::Instant::now();
        let out = replay(&sandbox, &[file]);
        let said = text(&out);
        assert_eq!(out.status.code(), Some(1), "{file}: {said}");
        assert!(said.contains(words), "{file}: {words}\n{said}");
        assert!(started.elapsed() < Duration::from_secs(30), "{file}");
    }
    // A file the take names in the kernel's folders is never read.
    let mut r = records.clone();
    let first = r.iter().position(|(op, _)| *op == OP_ATTACHMENT).unwrap();
    r.insert(
        first,
        (OP_ATTACHMENT, attachment_body(start, "/proc/kmsg", b"")),
    );
    std::fs::write(sandbox.path("kmsg.mcap"), take_of(&r)).unwrap();
    let started = std::time::Instant::now();
    let out = replay(&sandbox, &["kmsg.mcap"]);
    let said = text(&out);
    assert!(
        said.contains("/proc/kmsg (changed since the take)"),
        "{said}"
    );
    assert!(started.elapsed() < Duration::from_secs(30));
}

#[test]
fn a_full_disk_stops_the_recording_not_the_run() {
    let sandbox = Sandbox::new();
    // A file-size limit the take outgrows mid-run (EFBIG, as a full disk
    // gives ENOSPC; skyshow ignores the SIGXFSZ that would kill it).
    let out = Command::new("sh")
        .current_dir(sandbox.path(""))
        .arg("-c")
        .arg(format!(
            "ulimit -f 400; exec {} run shows/catch.yaml --fast --no-reload --status-s 0 --throws 3 --record full.mcap",
            env!("CARGO_BIN_EXE_skyshow")
        ))
        .output()
        .unwrap();
    let said = text(&out);
    assert!(out.status.success(), "{said}");
    assert_eq!(
        said.matches("recording stopped: cannot write full.mcap")
            .count(),
        1,
        "said once: {said}"
    );
    assert!(said.contains("throws 3, caught"), "the run went on: {said}");
    // What was flushed before the disk filled still reads (the 200 KB
    // hold the files and some seconds of the run, not all 12).
    let s = python_summary(&sandbox.path("full.mcap"), true);
    let ticks = s["topics"]["/skyshow/ticks"]["count"].as_u64().unwrap_or(0);
    assert!((30..357).contains(&ticks), "{ticks} ticks: {s}");

    // A folder that cannot be written: the run goes on unrecorded.
    let out = skyshow(&sandbox.path(""))
        .args([
            "run",
            "shows/catch.yaml",
            "--fast",
            "--no-reload",
            "--status-s",
            "0",
        ])
        .args(["--throws", "1", "--record", "/proc/skyshow/take.mcap"])
        .output()
        .unwrap();
    let said = text(&out);
    assert!(out.status.success(), "{said}");
    assert!(
        said.contains("cannot create the recording /proc/skyshow/take.mcap")
            && said.contains("the run goes on unrecorded"),
        "{said}"
    );
}

#[test]
fn the_live_stream_speaks_foxglove_and_keeps_the_loop_rate() {
    let sandbox = Sandbox::new();
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let mut run = skyshow(&sandbox.path(""))
        .args([
            "run",
            "shows/catch.yaml",
            "--no-reload",
            "--status-s",
            "0",
            "--no-record",
        ])
        .args(["--throws", "2", "--foxglove"])
        .arg(format!("127.0.0.1:{port}"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let client = Command::new("python3")
        .arg(crate::util::repo().join("tests/python/live_client.py"))
        .arg(format!("ws://127.0.0.1:{port}"))
        .args(["3", "/skyshow/ticks", "/joints/safe", "/scene"])
        .output()
        .expect("python3 with websockets (.ci/test installs it)");
    let _ = run.kill();
    let ran = run.wait_with_output().unwrap();
    assert!(client.status.success(), "{}\n{}", text(&client), text(&ran));
    let s: serde_json::Value = serde_json::from_slice(&client.stdout).unwrap();
    assert_eq!(s["subprotocol"], "foxglove.sdk.v1");
    assert_eq!(s["schemas"]["/joints/safe"], "foxglove.JointStates");
    assert_eq!(s["schemas"]["/scene"], "foxglove.SceneUpdate");
    let ticks = &s["topics"]["/skyshow/ticks"];
    let n = ticks["count"].as_u64().unwrap();
    // 3 s at 30 Hz: 90 ticks; the subscription starts mid-second.
    assert!((70..=100).contains(&n), "{n} ticks in 3 s: {s}");
    let k: Vec<u64> = ticks["ticks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_u64().unwrap())
        .collect();
    // In order, each once. A tick number may be missing where the loop
    // itself missed a deadline on a loaded machine (it skips to the next
    // one): a few, not a stream that drops what it is given.
    assert!(
        k.windows(2).all(|w| w[1] > w[0]),
        "ticks out of order: {k:?}"
    );
    let skipped: u64 = k.windows(2).map(|w| w[1] - w[0] - 1).sum();
    assert!(
        skipped <= 3,
        "{skipped} ticks missing from the stream: {k:?}"
    );
    let safe = s["topics"]["/joints/safe"]["count"].as_u64().unwrap();
    assert!(safe + 3 >= n, "{safe} setpoints for {n} ticks");
}

#[test]
fn the_live_stream_lets_foxglove_in_and_keeps_foreign_pages_and_greedy_clients_out() {
    use std::io::BufRead;
    let sandbox = Sandbox::new();
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    // Every interface, so the stream asks for its token; the probe
    // reaches it through loopback only.
    let mut run = skyshow(&sandbox.path(""))
        .args([
            "run",
            "shows/catch.yaml",
            "--no-reload",
            "--status-s",
            "0",
            "--no-record",
            "--max-s",
            "120",
            "--allow-origin",
            "https://app.foxglove.dev",
            "--foxglove",
        ])
        .arg(format!("0.0.0.0:{port}"))
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let mut out = std::io::BufReader::new(run.stdout.take().unwrap());
    let mut seen = String::new();
    let line = loop {
        let mut line = String::new();
        assert!(
            out.read_line(&mut line).unwrap() > 0,
            "no stream in:\n{seen}"
        );
        seen += &line;
        if line.contains("serving Foxglove on") {
            break line;
        }
    };
    std::thread::spawn(move || for _ in out.lines() {});
    // The console says where, with the token, and whom it lets in.
    let prefix = format!("ws://127.0.0.1:{port}/?token=");
    let token: String = line
        .split(&prefix)
        .nth(1)
        .unwrap_or_else(|| panic!("{line}"))
        .chars()
        .take_while(char::is_ascii_hexdigit)
        .collect();
    assert_eq!(token.len(), 32, "{line}");
    assert!(
        line.contains("no Origin")
            && line.contains("file://")
            && line.contains("https://app.foxglove.dev"),
        "{line}"
    );
    let probe = Command::new("python3")
        .arg(crate::util::repo().join("tests/python/live_probe.py"))
        .args([
            "127.0.0.1",
            &port.to_string(),
            &token,
            "https://app.foxglove.dev",
        ])
        .output()
        .expect("python3 with websockets (.ci/test installs it)");
    let _ = run.kill();
    let _ = run.wait();
    assert!(probe.status.success(), "{}", text(&probe));
    let r: serde_json::Value = serde_json::from_slice(&probe.stdout).unwrap();
    // Foxglove's clients: the subprotocol is the crate's server's, and its
    // first words come through.
    for case in [
        "no_origin",
        "desktop_file_origin",
        "named_origin",
        "localhost_name",
    ] {
        assert_eq!(r[case]["open"], true, "{case}: {r}");
        assert_eq!(r[case]["subprotocol"], "foxglove.sdk.v1", "{case}: {r}");
        assert_eq!(r[case]["op"], "serverInfo", "{case}: {r}");
    }
    for (case, status) in [
        ("foreign_origin", 403),
        ("null_origin", 403),
        ("rebound_host", 421),
        ("rebound_host_and_origin", 421),
        ("no_token", 401),
        ("wrong_token", 401),
    ] {
        assert_eq!(r[case]["open"], false, "{case}: {r}");
        assert_eq!(r[case]["status"], status, "{case}: {r}");
    }
    assert_eq!(r["refusal_text"]["status"], 421, "{r}");
    assert_eq!(r["refusal_text"]["lines"], 1, "{r}");
    assert_eq!(r["post"], 405, "{r}");
    assert_eq!(r["no_subprotocol"], 400, "{r}");
    assert_eq!(r["plain_get"], 400, "{r}");
    assert_eq!(r["oversized"], 431, "{r}");
    assert_eq!(r["slow"]["status"], 408, "{r}");
    assert!(r["slow"]["after_s"].as_f64().unwrap() < 6.0, "{r}");
    assert_eq!(r["oversized_message_closed"], true, "{r}");
    assert_eq!(r["greedy_fifth"]["status"], 503, "{r}");
    assert!(r["greedy_fifth"]["after_s"].as_f64().unwrap() < 2.0, "{r}");
    assert_eq!(r["greedy_other_address"]["open"], true, "{r}");
    // 16 idle connections, then 16 WebSockets that never read: every
    // place taken (503 at once), then let go within a few seconds, so a
    // new client is served.
    for case in ["idle", "silent"] {
        assert_eq!(r[format!("{case}_full")]["status"], 503, "{case}: {r}");
        let then = &r[format!("{case}_then")];
        assert_eq!(then["open"], true, "{case}: {r}");
        assert_eq!(then["op"], "serverInfo", "{case}: {r}");
        assert!(then["after_s"].as_f64().unwrap() < 10.0, "{case}: {r}");
    }
}

#[test]
fn a_recorded_sequence_played_as_the_camera_gives_the_balls_perceive_finds() {
    let sandbox = Sandbox::new();
    let camera = record_camera_take(&sandbox);
    let take = skyshow::record::Take::open(&sandbox.path("camera.mcap")).unwrap();
    let out = skyshow(&sandbox.path(""))
        .args(["perceive", "--colors", "red"])
        .arg(camera)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(
        take.observations.len(),
        lines.len(),
        "one observation per frame"
    );
    let mut seen = 0;
    for (o, line) in take.observations.iter().zip(&lines) {
        let t_s = line["t_s"].as_f64().unwrap();
        assert!(
            (o.capture_ns as f64 * 1e-9 - t_s).abs() < 1e-6,
            "{} vs {t_s}",
            o.capture_ns
        );
        let balls = line["balls"].as_array().unwrap();
        assert_eq!(o.balls.len(), balls.len(), "frame at {t_s} s");
        for (b, want) in o.balls.iter().zip(balls) {
            assert_eq!(b.color, want["color"]);
            for (k, key) in ["x_m", "y_m", "z_m"].iter().enumerate() {
                assert_eq!(
                    b.pos_m[k],
                    want[key].as_f64().unwrap(),
                    "frame at {t_s} s, {key}"
                );
            }
            seen += 1;
        }
    }
    assert!(seen > 10, "the throw was seen in {seen} frames");
}

#[test]
fn the_shipped_foxglove_layout_names_the_takes_own_topics() {
    let sandbox = Sandbox::new();
    assert!(record(&sandbox, "take.mcap", "1").status.success());
    let take = skyshow::record::Take::open(&sandbox.path("take.mcap")).unwrap();
    assert!(!take.ticks.is_empty());
    let layout: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(crate::util::repo().join("docs/foxglove/rehearsal.json")).unwrap(),
    )
    .unwrap();
    let summary = python_summary(&sandbox.path("take.mcap"), false);
    let topics = summary["topics"].as_object().unwrap();
    let text = layout["configById"].to_string();
    let mut named = 0;
    for t in [
        "/scene",
        "/skyshow/ticks",
        "/joints/safe",
        "/joints/desired",
        "/joints/clamped",
        "/joints/held_back",
        "/skyshow/transitions",
        "/log",
    ] {
        if text.contains(&format!("\"{t}")) {
            assert!(
                topics.contains_key(t),
                "the layout shows {t}, which takes do not have"
            );
            named += 1;
        }
    }
    assert_eq!(named, 8, "{text}");
    // Every panel the layout places is configured.
    let placed = layout["layout"].to_string();
    for id in layout["configById"].as_object().unwrap().keys() {
        assert!(placed.contains(&format!("\"{id}\"")), "{id} is not placed");
    }
}

#[test]
fn skyshow_sim_records_with_record_file_and_replay_says_it_has_no_show() {
    let sandbox = Sandbox::new();
    let out = skyshow(&sandbox.path(""))
        .args(["sim", "--throws", "2", "--fast", "--record", "sim.mcap"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    let take = skyshow::record::Take::open(&sandbox.path("sim.mcap")).unwrap();
    assert!(take.ticks.len() > 100 && take.truth.len() > 100);
    assert!(take.ticks.iter().all(|t| t.state == "standby"));
    assert!(
        take.files
            .keys()
            .any(|f| f.ends_with("shows/figures/sky.yaml"))
    );
    let out = replay(&sandbox, &["sim.mcap"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out).contains("a take of `skyshow sim` has none"),
        "{}",
        text(&out)
    );
}

#[test]
fn record_frames_adds_the_cameras_images() {
    let sandbox = Sandbox::new();
    let out = skyshow(&sandbox.path(""))
        .args([
            "run",
            "shows/catch.yaml",
            "--fast",
            "--no-reload",
            "--status-s",
            "0",
        ])
        .args([
            "--throws",
            "1",
            "--record",
            "frames.mcap",
            "--record-frames",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    let s = python_summary(&sandbox.path("frames.mcap"), true);
    let topics = &s["topics"];
    let color = &topics["/camera/color"];
    let depth = &topics["/camera/depth"];
    assert_eq!(color["schema"], "foxglove.CompressedImage", "{s}");
    assert_eq!(depth["schema"], "foxglove.RawImage");
    assert_eq!(color["first"]["format"], "jpeg");
    assert_eq!(depth["first"]["encoding"], "16UC1");
    assert_eq!(depth["first"]["width"], 640);
    assert_eq!(depth["first"]["step"], 1280);
    // One image pair per frame the show got.
    let frames = topics["/skyshow/observations"]["count"].as_u64().unwrap();
    assert!(frames > 20);
    assert_eq!(color["count"].as_u64().unwrap(), frames);
    assert_eq!(depth["count"].as_u64().unwrap(), frames);
    // Without the flag, no images.
    assert!(record(&sandbox, "plain.mcap", "1").status.success());
    let s = python_summary(&sandbox.path("plain.mcap"), false);
    assert!(
        s["topics"]
            .get("/camera/color")
            .is_none_or(|t| t["count"] == 0),
        "{s}"
    );
}

#[test]
fn replay_world_throws_the_takes_throws_at_the_edited_show() {
    let sandbox = Sandbox::new();
    assert!(record(&sandbox, "take.mcap", "3").status.success());
    let world = |args: &[&str]| {
        let out = skyshow(&sandbox.path(""))
            .args(["replay", "take.mcap", "--world", "--fast"])
            .args(args)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", text(&out));
        text(&out)
    };
    let said = world(&[]);
    assert!(
        said.contains("the throws are the take's (3 releases the same)"),
        "{said}"
    );
    assert!(said.contains("every throw went as it did"), "{said}");
    // Fingers closing 0.6 s before the catch: the balls bounce off.
    sandbox.edit(
        "shows/catch.yaml",
        "finger_lead_s: 0.12",
        "finger_lead_s: 0.6",
    );
    let said = world(&["--show", "shows/catch.yaml"]);
    assert!(said.contains("the throws are the take's"), "{said}");
    assert!(
        said.contains("throw 0: caught recorded, missed now"),
        "{said}"
    );
    let summary = said
        .lines()
        .find(|l| l.starts_with("skyshow replay --world: caught "))
        .unwrap_or_else(|| panic!("{said}"));
    assert!(summary.contains("of 3 recorded"), "{summary}");
    // Without --quiet the run's own lines are said (its transitions)...
    assert!(said.contains("wait -> catch"), "{said}");
    // ...with it, only replay's (issue 31).
    let quiet = world(&["--show", "shows/catch.yaml", "--quiet"]);
    assert!(!quiet.contains(" -> "), "{quiet}");
    assert!(!quiet.contains("skyshow run:"), "{quiet}");
    assert!(
        quiet
            .lines()
            .any(|l| l.starts_with("skyshow replay --world: caught ")),
        "{quiet}"
    );
}

#[test]
fn a_take_with_an_edit_during_the_run_replays_the_edit_on_its_tick() {
    let sandbox = Sandbox::new();
    let child = skyshow(&sandbox.path(""))
        .args(["run", "shows/catch.yaml", "--status-s", "0"])
        .args([
            "--throws",
            "3",
            "--interval-s",
            "3",
            "--record",
            "edited.mcap",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let take = sandbox.path("edited.mcap");
    wait_for_data(&take);
    std::thread::sleep(Duration::from_millis(2500));
    // The designer changes the settle time while the figure plays.
    sandbox.edit("shows/catch.yaml", "settle_s: 0.25", "settle_s: 0.5");
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", text(&out));
    assert!(text(&out).contains("show reloaded"), "{}", text(&out));

    let t = skyshow::record::Take::open(&take).unwrap();
    let accepted: Vec<_> = t.reloads.iter().filter(|r| r.accepted).collect();
    assert_eq!(accepted.len(), 1, "{:?}", t.reloads);
    assert!(
        t.versions
            .iter()
            .any(|(at, name, data)| *at == accepted[0].t_ns
                && name.ends_with("shows/catch.yaml")
                && String::from_utf8_lossy(data).contains("settle_s: 0.5")),
        "the edited version is attached at the reload"
    );
    // Against its own files, the reload made again on its tick: the same,
    // bit for bit, unless the live run missed ticks on a busy machine
    // (replay makes every tick), which replay then says.
    let out = replay(&sandbox, &["edited.mcap"]);
    let said = text(&out);
    let missed = t.ticks.iter().any(|k| k.skipped_before > 0);
    if missed {
        assert!(
            said.contains("the take missed") && said.contains("while it was recorded"),
            "{said}"
        );
    } else {
        assert!(said.contains("the same as the take:"), "{said}");
    }
    // Against --show, the edit is there from the start: it diverges.
    let out = replay(&sandbox, &["edited.mcap", "--show", "shows/catch.yaml"]);
    let said = text(&out);
    assert!(said.contains("reloaded its files 1 times"), "{said}");
}

#[test]
fn the_catch_experiment_records_a_take_that_replays() {
    let sandbox = Sandbox::new();
    let out = skyshow(&sandbox.path(""))
        .args(["experiment", "catch", "--throws", "2", "--seed", "3"])
        .args(["--record", "experiment.mcap"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    let take = skyshow::record::Take::open(&sandbox.path("experiment.mcap")).unwrap();
    assert_eq!(take.run["experiment"], "catch");
    assert!(take.transitions.len() >= 4, "{:?}", take.transitions);
    let out = replay(&sandbox, &["experiment.mcap"]);
    assert!(
        text(&out).contains("the same as the take:"),
        "{}",
        text(&out)
    );
}

#[test]
fn a_take_never_goes_over_a_file_that_is_not_one_nor_into_a_fifo() {
    let sandbox = Sandbox::new();
    let run = |record: &str| {
        skyshow(&sandbox.path(""))
            .args([
                "run",
                "shows/catch.yaml",
                "--fast",
                "--no-reload",
                "--status-s",
                "0",
            ])
            .args(["--throws", "1", "--record", record])
            .output()
            .unwrap()
    };
    // A FIFO would hold the run up at its first write.
    let fifo = sandbox.path("fifo.mcap");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let out = run("fifo.mcap");
    let said = text(&out);
    assert!(out.status.success(), "{said}");
    assert!(
        said.contains("will not record to fifo.mcap: it is not a regular file"),
        "{said}"
    );
    let out = replay(&sandbox, &["fifo.mcap"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out).contains("not a regular file"), "{}", text(&out));

    // Another show's file, or one linked to the run's own camera file.
    let juggle = std::fs::read(sandbox.path("shows/juggle.yaml")).unwrap();
    let out = run("shows/juggle.yaml");
    assert!(
        text(&out).contains("exists and is not a take"),
        "{}",
        text(&out)
    );
    assert_eq!(
        std::fs::read(sandbox.path("shows/juggle.yaml")).unwrap(),
        juggle
    );
    std::fs::hard_link(sandbox.path("shows/camera.yaml"), sandbox.path("link.mcap")).unwrap();
    let camera = std::fs::read(sandbox.path("shows/camera.yaml")).unwrap();
    let out = run("link.mcap");
    assert!(text(&out).contains("is not a take"), "{}", text(&out));
    assert_eq!(
        std::fs::read(sandbox.path("shows/camera.yaml")).unwrap(),
        camera
    );
    let out = skyshow(&sandbox.path(""))
        .args([
            "experiment",
            "catch",
            "--throws",
            "1",
            "--record",
            "shows/catch.yaml",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(text(&out).contains("is not a take"), "{}", text(&out));

    // Replaying a take into itself.
    assert!(run("take.mcap").status.success());
    let before = std::fs::read(sandbox.path("take.mcap")).unwrap();
    let out = replay(&sandbox, &["take.mcap", "--record", "take.mcap"]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    assert!(text(&out).contains("that is the take being replayed"));
    assert_eq!(std::fs::read(sandbox.path("take.mcap")).unwrap(), before);
    // An earlier take may be recorded over.
    assert!(run("take.mcap").status.success());
}

#[test]
fn replay_needs_the_takes_control_rate() {
    let sandbox = Sandbox::new();
    assert!(record(&sandbox, "take.mcap", "1").status.success());
    sandbox.edit(
        "shows/figures/sky.yaml",
        "control_rate_hz: 30",
        "control_rate_hz: 60",
    );
    let out = replay(&sandbox, &["take.mcap", "--show", "shows/catch.yaml"]);
    assert!(!out.status.success());
    assert!(
        text(&out).contains("runs at 60 Hz, the take at 30 Hz"),
        "{}",
        text(&out)
    );
}

/// A run in the hard world (spin, a tilted frame, blur, a red shirt) keeps
/// its conditions in the take, and replays bit for bit.
#[test]
fn a_take_of_the_hard_world_replays_bit_for_bit() {
    let sandbox = Sandbox::new();
    let out = skyshow(&sandbox.path(""))
        .args(["run", "shows/catch.yaml", "--fast", "--no-reload"])
        .args(["--status-s", "0", "--throws", "3", "--conditions", "hard"])
        .args(["--record", "hard.mcap"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    let out = replay(&sandbox, &["hard.mcap"]);
    let said = text(&out);
    assert!(out.status.success(), "{said}");
    assert!(said.contains("the same as the take:"), "{said}");
    // Replayed in a kind world instead, it would differ: the conditions
    // came from the take.
    let out = skyshow(&sandbox.path(""))
        .args(["run", "shows/catch.yaml", "--fast", "--no-reload"])
        .args(["--status-s", "0", "--throws", "3", "--record", "kind.mcap"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    let hard = std::fs::read(sandbox.path("hard.mcap")).unwrap();
    let kind = std::fs::read(sandbox.path("kind.mcap")).unwrap();
    assert_ne!(hard.len(), kind.len(), "the hard world made no other run");
}

/// Issue 31, item 6: a live take that cannot replay bit for bit says why.
/// The run is stopped (SIGSTOP) for 0.6 s while it records, so its loop
/// misses ticks on any machine; replay then names them.
#[test]
fn a_live_take_that_missed_ticks_says_so_when_it_replays_differently() {
    let sandbox = Sandbox::new();
    let child = skyshow(&sandbox.path(""))
        .args(["run", "shows/catch.yaml", "--status-s", "0", "--max-s", "6"])
        .args(["--record", "stalled.mcap"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let take = sandbox.path("stalled.mcap");
    wait_for_data(&take);
    std::thread::sleep(Duration::from_millis(1500));
    let pid = child.id() as libc::pid_t;
    // SAFETY: signals to the child this test started and has not reaped.
    unsafe { libc::kill(pid, libc::SIGSTOP) };
    std::thread::sleep(Duration::from_millis(600));
    unsafe { libc::kill(pid, libc::SIGCONT) };
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", text(&out));
    let t = skyshow::record::Take::open(&take).unwrap();
    let missed: u64 = t.ticks.iter().map(|k| k.skipped_before).sum();
    assert!(missed > 0, "the stop made the loop miss no tick");
    let said = text(&replay(&sandbox, &["stalled.mcap"]));
    assert!(!said.contains("the same as the take"), "{said}");
    assert!(
        said.lines().any(|l| l.starts_with(&format!(
            "skyshow replay: the take missed {missed} ticks while it was recorded (the first before tick "
        )) && l.contains("the machine was busy): replay makes every tick, so it cannot match the take from there")),
        "{said}"
    );
}
