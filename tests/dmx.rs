//! The DMX outputs: the patch's checks, and Art-Net and sACN packets from a
//! real run, received on loopback, matched against the setpoint log and
//! decoded by Wireshark's dissectors (tshark) as a second opinion.

use std::net::UdpSocket;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

use skyshow::figure::Figure;
use skyshow::output::Patch;

use crate::util::{Sandbox, repo, sky};

fn patch_errors(text: &str) -> String {
    let figure = sky();
    match Patch::from_str(Path::new("p.patch.yaml"), text, &figure) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(d) => d.to_string(),
    }
}

#[test]
fn the_shipped_patch_carries_every_joint() {
    let figure = sky();
    let patch = Patch::load(&repo().join("shows/figures/sky.patch.yaml"), &figure).unwrap();
    assert!(patch.unpatched.is_empty(), "{:?}", patch.unpatched);
    assert_eq!(patch.channels.len(), figure.joints.len());
    assert_eq!(patch.universes(), vec![1]);
    // 16-bit everywhere: steps well under a milliradian.
    for ch in &patch.channels {
        assert!(ch.bits16 && ch.resolution_rad() < 1e-4, "{ch:?}");
    }
}

#[test]
fn patch_mistakes_are_located() {
    for (text, place, words) in [
        (
            "channels:\n  l_elbow_flex: {address: 1}\n  no_such_joint: {address: 3}\n",
            "p.patch.yaml:3:3",
            "is not a joint of Sky",
        ),
        (
            "channels:\n  l_elbow_flex: {address: 512}\n",
            "p.patch.yaml:2:18",
            "from 1 to 511 for a 16-bit channel",
        ),
        (
            "channels:\n  l_elbow_flex: {address: 1}\n  jaw: {address: 2}\n",
            "p.patch.yaml:3:",
            "slot 2 of universe 1 is already `l_elbow_flex`'s",
        ),
        (
            "channels:\n  l_elbow_flex: {address: 1, max_rad: 1.0}\n",
            "p.patch.yaml:2:30",
            "must cover the joint's limits 0 to 2.3 rad",
        ),
        (
            "channels:\n  l_elbow_flex: {address: 1, bits: 12}\n",
            "p.patch.yaml:2:30",
            "`bits` must be 8 or 16",
        ),
        (
            "universe: 70000\nchannels:\n  l_elbow_flex: {address: 1}\n",
            "p.patch.yaml:1:1",
            "`universe` must be from 0 to 63999",
        ),
        (
            "channels:\n  l_elbow_flex: {address: 1, min_rad: .nan}\n",
            "p.patch.yaml:2:30",
            "must be a finite number, got NaN",
        ),
        (
            "channels:\n  l_elbow_flex: {address: 1, colour: red}\n",
            "p.patch.yaml:2:",
            "unknown field `colour`",
        ),
    ] {
        let e = patch_errors(text);
        assert!(e.contains(place) && e.contains(words), "{text}\n=> {e}");
    }
}

#[test]
fn eight_and_sixteen_bit_channels_round_trip() {
    let figure = sky();
    let text =
        "channels:\n  l_elbow_flex: {address: 1}\n  jaw: {address: 3, bits: 8, invert: true}\n";
    let patch = Patch::from_str(Path::new("p.yaml"), text, &figure).unwrap();
    assert_eq!(patch.unpatched.len(), figure.joints.len() - 2);
    for ch in &patch.channels {
        let j = &figure.joints[ch.joint];
        for k in 0..=20 {
            let rad = j.min_rad + (j.max_rad - j.min_rad) * k as f64 / 20.0;
            let (bytes, n) = ch.encode(rad);
            let back = ch.decode(&bytes[..n]);
            assert!((back - rad).abs() <= ch.resolution_rad() / 2.0 + 1e-12);
        }
        // Outside the range: clamped to its ends.
        let (lo, n) = ch.encode(j.min_rad - 5.0);
        assert!((ch.decode(&lo[..n]) - j.min_rad).abs() < 1e-12);
    }
    // Coarse byte first; inverted 8-bit: full scale at min_rad.
    let elbow = &patch.channels[0];
    assert_eq!(elbow.encode(2.3).0, [0xff, 0xff]);
    assert_eq!(elbow.encode(0.0).0, [0, 0]);
    let jaw = &patch.channels[1];
    assert_eq!(jaw.encode(figure.joints[jaw.joint].min_rad).0[0], 255);
}

/// Packets sent to a socket, until `quiet` passes with none.
fn receive(socket: UdpSocket, quiet: Duration) -> std::thread::JoinHandle<Vec<Vec<u8>>> {
    std::thread::spawn(move || {
        socket.set_read_timeout(Some(quiet)).unwrap();
        let mut packets = Vec::new();
        let mut buf = [0u8; 2048];
        // The first packet may take the run's start-up time.
        let mut waited = Duration::ZERO;
        loop {
            match socket.recv(&mut buf) {
                Ok(n) => packets.push(buf[..n].to_vec()),
                Err(_) if packets.is_empty() && waited < Duration::from_secs(60) => {
                    waited += quiet;
                }
                Err(_) => return packets,
            }
        }
    })
}

/// Runs the catch show in real time for two throws with `output` added.
fn run_with(sandbox: &Sandbox, output: &str) -> (std::process::Output, Vec<Vec<f64>>) {
    let log = sandbox.path("take.jsonl");
    let out = Command::new(env!("CARGO_BIN_EXE_skyshow"))
        .current_dir(sandbox.path(""))
        .args([
            "run",
            "shows/catch.yaml",
            "--throws",
            "2",
            "--interval-s",
            "1.5",
            "--no-reload",
            "--status-s",
            "0",
            "--output",
        ])
        .arg(format!("sim,{output},log:{}", log.display()))
        .output()
        .unwrap();
    let lines = std::fs::read_to_string(&log).unwrap_or_default();
    (out, crate::util::setpoint_rows(&lines, &sky()))
}

/// What a controller decodes from every packet, through `patch`: inside
/// each joint's limits, moving at most its velocity limit from one packet
/// to the next, and (when `ends_at_rest`) at rest in the last one, within
/// a step (half a step, or the step just inside a limit the rest value
/// lies on).
fn check_wire(slots: &[&[u8]], patch: &Patch, figure: &Figure, ends_at_rest: bool) {
    let dt = 1.0 / figure.control_rate_hz;
    let decode = |data: &[u8], ch: &skyshow::output::patch::Channel| {
        let n = if ch.bits16 { 2 } else { 1 };
        ch.decode(&data[ch.slot..ch.slot + n])
    };
    for (k, data) in slots.iter().enumerate() {
        for ch in &patch.channels {
            let j = &figure.joints[ch.joint];
            let got = decode(data, ch);
            assert!(
                got >= j.min_rad && got <= j.max_rad,
                "packet {k}: {} decodes {got}, outside {} to {}",
                j.name,
                j.min_rad,
                j.max_rad
            );
            if k > 0 {
                let step = (got - decode(slots[k - 1], ch)).abs();
                assert!(
                    step <= j.max_velocity_rad_s * dt * (1.0 + 1e-9),
                    "packet {k}: {} moves {step} rad in a tick, its limit {}",
                    j.name,
                    j.max_velocity_rad_s * dt
                );
            }
        }
    }
    if ends_at_rest {
        let last = slots.last().expect("packets");
        for ch in &patch.channels {
            let j = &figure.joints[ch.joint];
            let got = decode(last, ch);
            assert!(
                (got - j.rest_rad).abs() <= ch.resolution_rad() + 1e-12,
                "the last packet: {} decodes {got}, rest is {}",
                j.name,
                j.rest_rad
            );
        }
    }
}

/// Every packet's slots, decoded through the shipped patch, against the
/// log's setpoints, tick by tick, and on the wire's own terms.
fn check_against_log(slots: &[&[u8]], log: &[Vec<f64>]) {
    let figure = sky();
    let patch = Patch::load(&repo().join("shows/figures/sky.patch.yaml"), &figure).unwrap();
    assert!(log.len() > 90, "a run of two throws: {} ticks", log.len());
    assert_eq!(slots.len(), log.len(), "one packet per tick");
    check_wire(slots, &patch, &figure, true);
    let mut moved = 0.0f64;
    for (tick, (data, rad)) in slots.iter().zip(log).enumerate() {
        for ch in &patch.channels {
            let got = ch.decode(&data[ch.slot..ch.slot + 2]);
            let want = rad[ch.joint];
            // Half a step of rounding; while a joint moves at its velocity
            // limit the wire may lag a few steps behind rather than move
            // faster than the limit (docs/SAFETY.md): 2 mrad is 30 steps.
            assert!(
                (got - want).abs() <= 2e-3,
                "tick {tick}, joint {}: DMX says {got}, the log {want}",
                ch.joint
            );
            moved = moved.max((want - log[0][ch.joint]).abs());
        }
    }
    // The catch moved the arm: the test saw real motion, not a rest pose.
    assert!(moved > 0.3, "largest move {moved} rad");
}

/// Writes UDP payloads as a pcap file (raw IPv4, loopback) for tshark.
fn write_pcap(path: &Path, port: u16, packets: &[Vec<u8>]) {
    let mut f = Vec::new();
    f.extend_from_slice(&0xa1b2_c3d4u32.to_le_bytes());
    f.extend_from_slice(&2u16.to_le_bytes());
    f.extend_from_slice(&4u16.to_le_bytes());
    f.extend_from_slice(&[0; 8]);
    f.extend_from_slice(&65_535u32.to_le_bytes());
    f.extend_from_slice(&101u32.to_le_bytes()); // LINKTYPE_RAW
    for (k, p) in packets.iter().enumerate() {
        let total = 28 + p.len();
        f.extend_from_slice(&(k as u32).to_le_bytes());
        f.extend_from_slice(&0u32.to_le_bytes());
        f.extend_from_slice(&(total as u32).to_le_bytes());
        f.extend_from_slice(&(total as u32).to_le_bytes());
        let mut ip = vec![0x45, 0];
        ip.extend_from_slice(&(total as u16).to_be_bytes());
        ip.extend_from_slice(&[0, 0, 0x40, 0, 64, 17, 0, 0, 127, 0, 0, 1, 127, 0, 0, 1]);
        let sum = ip
            .chunks(2)
            .map(|c| u32::from(u16::from_be_bytes([c[0], c[1]])))
            .sum::<u32>();
        let sum = !(((sum & 0xffff) + (sum >> 16)) as u16);
        ip[10..12].copy_from_slice(&sum.to_be_bytes());
        f.extend_from_slice(&ip);
        f.extend_from_slice(&40_000u16.to_be_bytes());
        f.extend_from_slice(&port.to_be_bytes());
        f.extend_from_slice(&((8 + p.len()) as u16).to_be_bytes());
        f.extend_from_slice(&0u16.to_be_bytes());
        f.extend_from_slice(p);
    }
    std::fs::write(path, f).unwrap();
}

/// tshark's fields, one line per packet, tab-separated.
fn tshark(pcap: &Path, extra: &[&str], fields: &[&str]) -> Vec<Vec<String>> {
    let mut c = Command::new("tshark");
    c.arg("-r").arg(pcap).args(extra).args(["-T", "fields"]);
    for f in fields {
        c.args(["-e", f]);
    }
    let out = c
        .output()
        .expect("tshark (Debian's tshark package; .ci/setup installs it)");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| l.split('\t').map(str::to_string).collect())
        .collect()
}

#[test]
fn artnet_carries_every_setpoint_of_a_run() {
    let sandbox = Sandbox::new();
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = socket.local_addr().unwrap().port();
    let rx = receive(socket, Duration::from_millis(1500));
    let (out, log) = run_with(&sandbox, &format!("artnet:127.0.0.1:{port}"));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let all = rx.join().unwrap();
    // Each tick: the frame's ArtDmx, then an ArtSync that releases it.
    assert_eq!(all.len() % 2, 0, "{} packets", all.len());
    let (packets, syncs): (Vec<Vec<u8>>, Vec<Vec<u8>>) = all
        .chunks(2)
        .map(|pair| (pair[0].clone(), pair[1].clone()))
        .unzip();
    for p in &packets {
        assert_eq!(p.len(), 530);
        assert_eq!(&p[..12], b"Art-Net\0\x00\x50\x00\x0e");
        assert_eq!((p[14], p[15]), (1, 0), "universe 1");
    }
    for p in &syncs {
        assert_eq!(p, b"Art-Net\0\x00\x52\x00\x0e\x00\x00");
    }
    // Sequence numbers count 1..=255 and round again (0 means "none").
    for w in packets.windows(2) {
        let next = if w[0][12] == 255 { 1 } else { w[0][12] + 1 };
        assert_eq!(w[1][12], next);
    }
    let slots: Vec<&[u8]> = packets.iter().map(|p| &p[18..]).collect();
    check_against_log(&slots, &log);

    let pcap = sandbox.path("artnet.pcap");
    write_pcap(&pcap, 6454, &all);
    let rows = tshark(
        &pcap,
        &[],
        &[
            "artnet.header.opcode",
            "artnet.output.universe",
            "artnet.output.length",
            "artnet.output.sequence",
        ],
    );
    assert_eq!(rows.len(), all.len());
    for (pair, p) in rows.chunks(2).zip(&packets) {
        let (r, sync) = (&pair[0], &pair[1]);
        assert_eq!(r[0], "0x5000", "{r:?}");
        assert_eq!(r[1], "1");
        assert_eq!(r[2], "512");
        assert_eq!(r[3], p[12].to_string());
        assert_eq!(sync[0], "0x5200", "ArtSync: {sync:?}");
    }
}

#[test]
fn sacn_carries_every_setpoint_and_ends_its_stream() {
    let sandbox = Sandbox::new();
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = socket.local_addr().unwrap().port();
    let rx = receive(socket, Duration::from_millis(1500));
    let (out, log) = run_with(&sandbox, &format!("sacn:127.0.0.1:{port}"));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let all = rx.join().unwrap();
    // Each tick: the data packet, then a Universe Synchronization packet on
    // universe 1 (the data names it); the stream ends with three
    // terminated data packets.
    let (syncs, packets): (Vec<Vec<u8>>, Vec<Vec<u8>>) =
        all.iter().cloned().partition(|p| p.len() == 49);
    assert!(packets.len() > 3);
    assert_eq!(syncs.len(), packets.len() - 3, "a sync after every frame");
    for (k, p) in all.iter().enumerate() {
        let want = if k < 2 * syncs.len() && k % 2 == 1 {
            49
        } else {
            638
        };
        assert_eq!(p.len(), want, "packet {k}");
    }
    let (data, ends) = packets.split_at(packets.len() - 3);
    for p in &packets {
        assert_eq!(p.len(), 638);
        assert_eq!(&p[4..16], b"ASC-E1.17\0\0\0");
        assert_eq!(u16::from_be_bytes([p[113], p[114]]), 1, "universe 1");
        assert_eq!(
            u16::from_be_bytes([p[109], p[110]]),
            1,
            "synchronised by universe 1"
        );
        assert_eq!(p[125], 0, "start code");
    }
    for (k, p) in syncs.iter().enumerate() {
        assert_eq!(&p[18..22], &[0, 0, 0, 8], "VECTOR_ROOT_E131_EXTENDED");
        assert_eq!(
            &p[40..44],
            &[0, 0, 0, 1],
            "VECTOR_E131_EXTENDED_SYNCHRONIZATION"
        );
        assert_eq!(p[44], (k as u8).wrapping_add(1), "sync sequence");
        assert_eq!(u16::from_be_bytes([p[45], p[46]]), 1);
        assert_eq!(&p[22..38], &packets[0][22..38], "the same CID");
    }
    assert!(data.iter().all(|p| p[112] == 0));
    assert!(
        ends.iter().all(|p| p[112] == 0x40),
        "three stream-terminated packets"
    );
    for w in packets.windows(2) {
        assert_eq!(w[1][111], w[0][111].wrapping_add(1));
    }
    let slots: Vec<&[u8]> = data.iter().map(|p| &p[126..]).collect();
    check_against_log(&slots, &log);

    let pcap = sandbox.path("sacn.pcap");
    write_pcap(&pcap, 5568, &packets);
    let rows = tshark(
        &pcap,
        &["--enable-heuristic", "acn", "-o", "acn.dmx_enable:TRUE"],
        &[
            "acn.dmx.universe",
            "acn.dmx.source_name",
            "acn.dmx.priority",
            "acn.dmx.option_s",
            "acn.dmx.count",
        ],
    );
    assert_eq!(rows.len(), packets.len());
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r[0], "1", "{r:?}");
        assert_eq!(r[1], "skyshow Sky");
        assert_eq!(r[2], "100");
        let terminated = k >= data.len();
        assert!(
            (r[3] == "1" || r[3] == "True") == terminated,
            "packet {k}: {r:?}"
        );
        assert_eq!(r[4], "513");
    }
}

#[test]
fn a_dmx_output_needs_a_patch_that_fits() {
    let sandbox = Sandbox::new();
    let bad = sandbox.path("bad.patch.yaml");
    std::fs::write(&bad, "channels:\n  l_elbow_flex: {address: 600}\n").unwrap();
    for (patch, words) in [
        (bad.display().to_string(), "bad.patch.yaml:2:18"),
        ("missing.patch.yaml".to_string(), "cannot read the patch"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_skyshow"))
            .current_dir(sandbox.path(""))
            .args([
                "run",
                "shows/catch.yaml",
                "--throws",
                "1",
                "--output",
                "sim,artnet:127.0.0.1:9",
                "--patch",
                &patch,
            ])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(words), "{err}");
    }
    let run = |output: &str| {
        let out = Command::new(env!("CARGO_BIN_EXE_skyshow"))
            .current_dir(sandbox.path(""))
            .args(["run", "shows/catch.yaml", "--throws", "1"])
            .arg("--output")
            .arg(output)
            .output()
            .unwrap();
        assert!(!out.status.success());
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    // A figure on the network moves in real time: not with --fast.
    let out = Command::new(env!("CARGO_BIN_EXE_skyshow"))
        .current_dir(sandbox.path(""))
        .args(["run", "shows/catch.yaml", "--fast", "--throws", "1"])
        .args(["--output", "log:x.jsonl,sacn:127.0.0.1:9"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("--fast runs on simulated time, and the figure behind `sacn:127.0.0.1:9` moves in real time"),
        "{err}"
    );
    // The figure file's patch carries universe 1 only.
    let err = run("sim,sacn:2@127.0.0.1:9");
    assert!(
        err.contains("puts no joint on universe 2 (it uses 1)") && err.contains("sky.patch.yaml"),
        "{err}"
    );
    // Without `patch:` in the figure file and no --patch, nothing to send.
    let figure = sandbox.path("shows/figures/sky.yaml");
    let text = std::fs::read_to_string(&figure).unwrap();
    assert!(text.contains("\npatch: sky.patch.yaml\n"));
    std::fs::write(&figure, text.replace("\npatch: sky.patch.yaml\n", "\n")).unwrap();
    let err = run("sim,artnet:127.0.0.1:9");
    assert!(
        err.contains(
            "sky.yaml: the figure file names no DMX patch for the artnet:127.0.0.1:9 output"
        ),
        "{err}"
    );
}

#[test]
fn a_channel_coarser_than_a_tick_of_motion_is_refused_at_its_line() {
    // Before: accepted because the range covers the limits; rounding then
    // put l_thumb 0.39 rad past its limit and stepped 29 times a joint's
    // velocity limit on the wire.
    let e =
        patch_errors("channels:\n  l_thumb: {address: 1, bits: 8, min_rad: -100, max_rad: 100}\n");
    assert!(
        e.contains("p.patch.yaml:2:25")
            && e.contains("an 8-bit channel over -100 to 100 rad moves in steps of 0.784")
            && e.contains("use 16 bits or a narrower range"),
        "{e}"
    );
    // Fine enough for the joint's speed, but coarser than a step may be.
    let e = patch_errors("channels:\n  l_elbow_flex: {address: 1, bits: 8, max_rad: 3}\n");
    assert!(
        e.contains("p.patch.yaml:2:30") && e.contains("coarser than the 0.01 rad a step may be"),
        "{e}"
    );

    // 16 bits over a wide range is fine.
    let figure = sky();
    Patch::from_str(
        Path::new("p.yaml"),
        "channels:\n  l_thumb: {address: 1, min_rad: -100, max_rad: 100}\n",
        &figure,
    )
    .unwrap();
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]
    /// Whatever patch loads and whatever the show asks for, what a
    /// controller decodes is inside the limits, within the velocity limit
    /// per tick, and at rest after the e-stop's ease.
    #[test]
    fn the_wire_keeps_the_envelopes_promise_for_any_patch_that_loads(
        bits16 in proptest::bool::ANY,
        below in 0.0f64..0.5,
        above in 0.0f64..0.5,
        invert in proptest::bool::ANY,
        targets in proptest::collection::vec(-4.0f64..4.0, 20..80),
    ) {
        use skyshow::envelope::Envelope;
        use skyshow::output::patch::ChannelEncoder;
        let figure = sky();
        let names = ["jaw", "eye_pan", "l_thumb", "pelvis_tilt"];
        let mut text = String::from("channels:\n");
        for (k, name) in names.iter().enumerate() {
            let j = &figure.joints[figure.joint_id(name).unwrap().0];
            text += &format!(
                "  {name}: {{address: {}, bits: {}, min_rad: {}, max_rad: {}, invert: {invert}}}\n",
                1 + 2 * k,
                if bits16 { 16 } else { 8 },
                j.min_rad - below,
                j.max_rad + above
            );
        }
        let Ok(patch) = Patch::from_str(Path::new("p.yaml"), &text, &figure) else {
            // Too coarse: refused at load, which is the other half of the rule.
            return Ok(());
        };
        let mut env = Envelope::new(figure.clone(), &figure.rest_pose());
        let mut encoders: Vec<ChannelEncoder> = patch
            .channels
            .iter()
            .map(|c| ChannelEncoder::new(c, &figure.joints[c.joint], figure.control_rate_hz))
            .collect();
        let mut packets: Vec<Vec<u8>> = Vec::new();
        let mut send = |pose: &skyshow::envelope::SafePose, encoders: &mut Vec<ChannelEncoder>| {
            let mut slots = vec![0u8; 512];
            for (c, e) in patch.channels.iter().zip(encoders.iter_mut()) {
                let (b, n) = c.bytes_of_step(e.step(c, pose.pose().rad[c.joint]));
                slots[c.slot..c.slot + n].copy_from_slice(&b[..n]);
            }
            packets.push(slots);
        };
        for t in &targets {
            let mut want = figure.rest_pose();
            for c in &patch.channels {
                want.rad[c.joint] = *t;
            }
            let safe = env.apply(&want);
            send(&safe, &mut encoders);
        }
        for _ in 0..200 {
            let (safe, settled) = env.ease_toward(&figure.rest_pose());
            send(&safe, &mut encoders);
            if settled {
                break;
            }
        }
        // A few ticks at rest: the wire settles on the nearest step.
        for _ in 0..3 {
            let safe = env.apply(&figure.rest_pose());
            send(&safe, &mut encoders);
        }
        let slots: Vec<&[u8]> = packets.iter().map(|p| &p[..]).collect();
        check_wire(&slots, &patch, &figure, true);
    }
}

/// Swings the left elbow away from rest, and stalls once at `stall_at` for
/// `stall`.
struct Staller {
    figure: std::sync::Arc<Figure>,
    stall_at: u64,
    stall: Duration,
}

impl skyshow::runtime::Controller for Staller {
    fn tick(&mut self, input: &skyshow::runtime::TickInput) -> skyshow::runtime::TickOutput {
        if input.tick == self.stall_at {
            std::thread::sleep(self.stall);
        }
        let mut p = self.figure.rest_pose();
        p.set(self.figure.joint_id("l_elbow_flex").unwrap(), 1.8);
        p.set(self.figure.joint_id("l_forearm_roll").unwrap(), 1.2);
        p.into()
    }
}

/// Runs `Staller` in real time through an sACN output to a loopback port:
/// the report and every packet received.
fn stalled_run(stall: Duration) -> (skyshow::runtime::RunReport, Vec<Vec<u8>>, Vec<String>, u16) {
    use skyshow::clock::RealClock;
    use skyshow::output::{DmxOutput, DmxTarget, FigureOutput};
    use skyshow::runtime::{LoopConfig, NoSensors, StopFlag, WatchdogConfig};
    let figure = sky();
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = socket.local_addr().unwrap().port();
    let rx = receive(socket, Duration::from_millis(1000));
    let patch = Patch::load(&repo().join("shows/figures/sky.patch.yaml"), &figure).unwrap();
    let mut out = DmxOutput::open(
        DmxTarget::Sacn {
            universe: None,
            host: Some("127.0.0.1".into()),
            port,
        },
        patch,
        &figure,
    )
    .unwrap();
    let said = std::sync::Arc::new(std::sync::Mutex::new(Vec::<String>::new()));
    let notes = said.clone();
    let mut c = Staller {
        figure: figure.clone(),
        stall_at: 40,
        stall,
    };
    let report = skyshow::runtime::drive(
        &mut NoSensors,
        std::sync::Arc::new(RealClock::new()),
        &figure,
        &mut c,
        &mut out as &mut dyn FigureOutput,
        StopFlag::new(),
        LoopConfig {
            max_ticks: Some(70),
            watchdog: Some(WatchdogConfig {
                notify: Some(std::sync::Arc::new(move |t: &str| {
                    notes.lock().unwrap().push(t.to_string())
                })),
                ..WatchdogConfig::default()
            }),
            ..LoopConfig::default()
        },
    )
    .unwrap();
    drop(out);
    let packets = rx.join().unwrap();
    // The notes are said on threads of their own.
    std::thread::sleep(Duration::from_millis(100));
    let said = said.lock().unwrap().clone();
    (report, packets, said, port)
}

#[test]
fn a_stalled_loop_is_eased_to_rest_by_the_watchdog_through_the_wire() {
    // Before: a loop that stopped ticking (a frame stamped 1e300 made it
    // spin) sent nothing more, ignored Ctrl-C, and a DMX controller held
    // the last frame with the arm out.
    let figure = sky();
    let patch = Patch::load(&repo().join("shows/figures/sky.patch.yaml"), &figure).unwrap();
    let (report, packets, said, port) = stalled_run(Duration::from_millis(1500));
    let e = report.estop.as_ref().expect("an e-stop");
    assert!(
        matches!(&e.reason, skyshow::runtime::StopReason::Watchdog(w)
            if w.contains("had not finished a tick for 0.1") && w.contains("in the show's tick, tick 40")),
        "{e}"
    );
    assert!(e.reached_rest, "{e}");
    let trip = report.watchdog.as_ref().expect("the watchdog's report");
    assert_eq!(trip.outputs, format!("sacn:127.0.0.1:{port}"));
    // Data packets (638 bytes), syncs (49) after each but the last three.
    let data: Vec<&Vec<u8>> = packets.iter().filter(|p| p.len() == 638).collect();
    let (frames, ends) = data.split_at(data.len() - 3);
    assert!(
        ends.iter().all(|p| p[112] == 0x40),
        "three stream-terminated packets end it"
    );
    assert!(frames.iter().all(|p| p[112] == 0));
    // 40 ticks of the loop, then the watchdog's ease (elbow 1.8 rad from
    // rest at 5 rad/s: more than ten ticks), then nothing from the loop.
    assert!(frames.len() > 40 + 10, "{} frames", frames.len());
    assert!(frames.len() < 40 + 60, "{} frames", frames.len());
    for w in data.windows(2) {
        assert_eq!(w[1][111], w[0][111].wrapping_add(1), "one sequence, no gap");
    }
    let slots: Vec<&[u8]> = frames.iter().map(|p| &p[126..]).collect();
    check_wire(&slots, &patch, &figure, true);
    // The loop's last frame had the arm out.
    let elbow = &patch.channels[figure.joint_id("l_elbow_flex").unwrap().0];
    assert!(elbow.decode(&slots[39][elbow.slot..elbow.slot + 2]) > 1.0);
    assert!(
        said.iter()
            .any(|s| s.contains("easing the figure to rest through sacn")),
        "{said:?}"
    );
    assert!(said.iter().any(|s| s.contains("at rest after")), "{said:?}");
}

#[test]
fn an_ordinary_missed_tick_does_not_trip_the_watchdog() {
    let (report, packets, said, _) = stalled_run(Duration::from_millis(45));
    assert!(report.watchdog.is_none(), "{:?}", report.watchdog);
    assert!(said.is_empty(), "{said:?}");
    let e = report.estop.expect("the run's end");
    assert_eq!(e.reason, skyshow::runtime::StopReason::OutOfTicks);
    assert!(packets.len() > 70);
}
