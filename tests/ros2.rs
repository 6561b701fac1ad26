//! ROS 2 over DDS against an independent DDS implementation: Eclipse
//! Cyclone DDS through its Python binding (`tests/python/ros2_peer.py`),
//! with ROS 2's wire names. Every test runs in a private network namespace
//! of its own (`unshare -n`: loopback only, multicast on), so no packet
//! leaves the machine and tests running at once never see each other;
//! readers and writers wait for their match before anything is counted.
//! The two-host test joins two namespaces with a veth pair and moves one
//! host's clock with libfaketime (namespaces share the wall clock).

use std::path::Path;
use std::process::{Command, Output};

use crate::util::repo;

/// The namespace's set-up: loopback up, with multicast and its route.
const PRIVATE_NET: &str = "set -e; ip link set lo up; ip link set lo multicast on; ip route add 224.0.0.0/4 dev lo; set +e";

/// Runs `script` (bash) in a private network namespace, in the repo.
fn in_private_network(script: &str) -> Output {
    let out = Command::new("unshare")
        .args(["-n", "bash", "-c", &format!("{PRIVATE_NET}\n{script}")])
        .current_dir(repo())
        .env("SKYSHOW", env!("CARGO_BIN_EXE_skyshow"))
        .env("PEER", repo().join("tests/python/ros2_peer.py"))
        .env_remove("ROS_DOMAIN_ID")
        .env_remove("SKYSHOW_DDS_INTERFACE")
        .output()
        .expect("unshare (util-linux) and ip (iproute2): .ci/setup installs them; the tests run as root");
    assert!(
        !String::from_utf8_lossy(&out.stderr).contains("unshare failed"),
        "a private network namespace is needed (root): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A simulated take with `args` (`skyshow record-sim`), in `dir`/seq.
fn recorded(dir: &Path, args: &[&str]) -> std::path::PathBuf {
    let seq = dir.join("seq");
    let rec = Command::new(env!("CARGO_BIN_EXE_skyshow"))
        .arg("record-sim")
        .arg(&seq)
        .args(args)
        .current_dir(repo())
        .output()
        .unwrap();
    assert!(rec.status.success(), "{}", text(&rec.stderr));
    seq
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn json_file(p: &Path) -> serde_json::Value {
    let t = std::fs::read_to_string(p).unwrap_or_default();
    serde_json::from_str(t.trim()).unwrap_or_else(|e| panic!("{}: {e}: {t}", p.display()))
}

#[test]
fn joint_states_reach_an_independent_dds_reader_within_the_limits() {
    let dir = tempfile::tempdir().unwrap();
    let peer_out = dir.path().join("peer.json");
    let out = in_private_network(&format!(
        "python3 \"$PEER\" joints 60 40 > {peer} &
         P=$!
         timeout 60 \"$SKYSHOW\" run shows/catch.yaml --output sim,ros2 --max-s 8 --no-reload --no-record --no-realtime
         echo \"skyshow exit $?\"
         wait $P",
        peer = peer_out.display()
    ));
    let console = text(&out.stdout);
    assert!(
        console.contains("skyshow exit 0"),
        "{console}\n{}",
        text(&out.stderr)
    );
    let p = json_file(&peer_out);
    assert_eq!(p["matched"], true, "{p}");
    assert_eq!(p["count"], 60, "{p}");
    let figure = crate::util::sky();
    let names: Vec<String> = figure.joints.iter().map(|j| j.name.clone()).collect();
    assert_eq!(p["names"], serde_json::json!(names));
    // Each sample inside the figure's limits, as the envelope promised.
    for row in p["positions"].as_array().unwrap() {
        let row = row.as_array().unwrap();
        assert_eq!(row.len(), figure.joints.len());
        for (v, j) in row.iter().zip(&figure.joints) {
            let v = v.as_f64().unwrap();
            assert!(
                v >= j.min_rad - 1e-12 && v <= j.max_rad + 1e-12,
                "{}: {v}",
                j.name
            );
        }
    }
    // Stamps on the ticks' deadlines, on this clock: a whole number of
    // periods apart (one, unless a loaded machine made the loop skip one).
    let stamps: Vec<u64> = p["stamps_ns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_u64().unwrap())
        .collect();
    let period_ns = 1e9 / figure.control_rate_hz;
    let mut one_apart = 0;
    for w in stamps.windows(2) {
        let periods = (w[1] as f64 - w[0] as f64) / period_ns;
        assert!(
            periods >= 0.97 && (periods - periods.round()).abs() < 0.03,
            "stamps {periods} periods apart"
        );
        one_apart += usize::from(periods.round() == 1.0);
    }
    assert!(
        one_apart * 10 >= stamps.len() * 9,
        "{one_apart} of {}",
        stamps.len()
    );
    let now = skyshow::ros2::stamps::unix_now_ns();
    assert!(now.abs_diff(stamps[0]) < 120_000_000_000);
    // The second decoder (rosbags) reads the same message.
    assert_eq!(p["rosbags_names"], p["names"]);
}

#[test]
fn telemetry_reaches_ros_and_an_estop_message_eases_the_figure_to_rest() {
    let dir = tempfile::tempdir().unwrap();
    let topics = dir.path().join("topics.json");
    let estop = dir.path().join("estop.json");
    let out = in_private_network(&format!(
        "python3 \"$PEER\" topics 9 > {topics} &
         T=$!
         python3 \"$PEER\" estop 7 > {estop} &
         E=$!
         timeout 60 \"$SKYSHOW\" run shows/catch.yaml --output sim,ros2 --max-s 40 --no-reload --no-record --no-realtime --throws 5
         echo \"skyshow exit $?\"
         wait $T $E",
        topics = topics.display(),
        estop = estop.display()
    ));
    let console = text(&out.stdout);
    assert!(
        console.contains("an e-stop message on /skyshow/estop (ROS 2)"),
        "{console}\n{}",
        text(&out.stderr)
    );
    assert!(console.contains("at rest after"), "{console}");
    assert!(console.contains("skyshow exit 0"), "{console}");
    let e = json_file(&estop);
    assert_eq!(e["matched"], true);
    let t = json_file(&topics);
    for k in ["ball", "hand_target", "transitions", "state"] {
        assert!(t[k].as_u64().unwrap() > 0, "{k}: {t}");
    }
    assert!(t["catch"].as_u64().unwrap() > 0, "{t}");
    assert_eq!(t["ball_frame"], "world");
    let lines: Vec<&str> = t["transition_lines"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|l| l.as_str())
        .collect();
    assert!(
        lines
            .iter()
            .any(|l| l.contains("wait -> catch (ball_incoming)")),
        "{lines:?}"
    );
    assert_eq!(t["rosbags_ball_xyz"], t["ball_xyz"]);
    assert_eq!(t["rosbags_transition"].as_str(), lines.first().copied());
}

#[test]
fn a_show_runs_on_a_camera_published_over_ros_2() {
    let dir = tempfile::tempdir().unwrap();
    let seq = recorded(dir.path(), &["--throws", "2", "--seed", "2"]);
    let peer = dir.path().join("cam.json");
    let out = in_private_network(&format!(
        "python3 \"$PEER\" camera {seq} /camera/camera 13 > {peer} &
         P=$!
         timeout 60 \"$SKYSHOW\" run shows/catch.yaml --camera ros2 --output log:{log} --max-s 11 --no-reload --no-record --no-realtime
         echo \"skyshow exit $?\"
         wait $P",
        seq = seq.display(),
        peer = peer.display(),
        log = dir.path().join("run.jsonl").display()
    ));
    let console = text(&out.stdout);
    assert!(
        console.contains("skyshow exit 0"),
        "{console}\n{}",
        text(&out.stderr)
    );
    assert!(
        console.contains("a ROS 2 camera (/camera/camera/color/image_raw"),
        "{console}"
    );
    assert!(
        console.contains("the camera's stamps are on this clock"),
        "{console}"
    );
    // The thrown ball was seen and the show went to catch it.
    assert!(
        console.contains("wait -> catch (ball_incoming)"),
        "{console}"
    );
    let p = json_file(&peer);
    assert!(p["frames_sent"].as_u64().unwrap() > 60, "{p}");
}

#[test]
fn a_vanished_camera_publisher_is_an_outage_and_the_loop_keeps_ticking() {
    let dir = tempfile::tempdir().unwrap();
    let seq = recorded(dir.path(), &["--throws", "1"]);
    let out = in_private_network(&format!(
        "python3 \"$PEER\" camera {seq} /camera/camera 3 > /dev/null &
         timeout 60 \"$SKYSHOW\" run shows/catch.yaml --camera ros2 --output log:{log} --max-s 9 --no-reload --no-record --no-realtime
         echo \"skyshow exit $?\"",
        seq = seq.display(),
        log = dir.path().join("run.jsonl").display()
    ));
    let console = text(&out.stdout);
    assert!(
        console.contains("skyshow exit 0"),
        "{console}\n{}",
        text(&out.stderr)
    );
    assert!(
        console.contains("the camera's publisher is gone?); the show goes on without the camera"),
        "{console}"
    );
    // The loop kept ticking through the outage, to the run's end (9 s at
    // 30 Hz); a loaded machine may miss a tick or two.
    let ticks: u64 = console
        .lines()
        .find(|l| l.contains(" ticks, ") && l.contains(" missed ("))
        .and_then(|l| l.split("skyshow run: ").nth(1))
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{console}"));
    assert!(ticks >= 270, "{console}");
}

#[test]
fn each_message_type_s_encoding_is_read_by_a_second_decoder() {
    use rustdds::no_key::SerializerAdapter;
    use skyshow::ros2::msg::*;
    fn cdr<M: RosMessage>(m: &M) -> String {
        let body = rustdds::CDRSerializerAdapter::<M>::to_bytes(m).unwrap();
        // The encapsulation header: plain CDR, little-endian.
        let mut b = vec![0u8, 1, 0, 0];
        b.extend_from_slice(&body);
        b.iter().map(|x| format!("{x:02x}")).collect()
    }
    let header = Header {
        stamp: Time {
            sec: 1_766_000_000,
            nanosec: 123_456_789,
        },
        frame_id: "world".into(),
    };
    let balls = [skyshow::perception::BallDetection {
        color: "red".into(),
        pos_m: nalgebra::Vector3::new(0.5, -0.25, 1.125),
        u_px: 0.0,
        v_px: 0.0,
        radius_px: 0.0,
        depth_pixels: 0,
    }];
    let cases: Vec<(&str, String)> = vec![
        (
            "sensor_msgs/msg/JointState",
            cdr(&JointState {
                header: header.clone(),
                name: vec!["neck_nod".into(), "jaw".into()],
                position: vec![0.25, -0.5],
                ..JointState::default()
            }),
        ),
        (
            "sensor_msgs/msg/Image",
            cdr(&Image {
                header: header.clone(),
                height: 1,
                width: 2,
                encoding: "bgr8".into(),
                is_bigendian: 0,
                step: 6,
                data: vec![1, 2, 3, 4, 5, 6],
            }),
        ),
        (
            "sensor_msgs/msg/CameraInfo",
            cdr(&CameraInfo {
                header: header.clone(),
                width: 640,
                height: 480,
                distortion_model: "plumb_bob".into(),
                d: vec![0.0; 5],
                k: [570.0, 0.0, 319.5, 0.0, 570.0, 239.5, 0.0, 0.0, 1.0],
                ..CameraInfo::default()
            }),
        ),
        (
            "trajectory_msgs/msg/JointTrajectory",
            cdr(&JointTrajectory {
                header: header.clone(),
                joint_names: vec!["jaw".into()],
                points: vec![JointTrajectoryPoint {
                    positions: vec![0.125],
                    time_from_start: Duration::from_ns(33_333_333),
                    ..JointTrajectoryPoint::default()
                }],
            }),
        ),
        (
            "geometry_msgs/msg/PointStamped",
            cdr(&PointStamped {
                header: header.clone(),
                point: Point {
                    x: 1.5,
                    y: 2.5,
                    z: -3.5,
                },
            }),
        ),
        (
            "std_msgs/msg/String",
            cdr(&StringMsg {
                data: "wait -> catch (ball_incoming)".into(),
            }),
        ),
        ("std_msgs/msg/Empty", cdr(&Empty::default())),
        (
            "vision_msgs/msg/Detection3DArray",
            cdr(&skyshow::ros2::observations::to_message(
                1_766_000_000_123_456_789,
                &balls,
                Some(nalgebra::Vector3::new(0.0, 2.0, 1.6)),
            )),
        ),
    ];
    let script = r#"
import sys, json
from rosbags.typesys import Stores, get_typestore, get_types_from_msg
store = get_typestore(Stores.ROS2_HUMBLE)
# vision_msgs 4.x (Humble, Jazzy), which rosbags does not ship.
vision = {
    'vision_msgs/msg/ObjectHypothesis': 'string class_id\nfloat64 score',
    'vision_msgs/msg/ObjectHypothesisWithPose': 'vision_msgs/ObjectHypothesis hypothesis\ngeometry_msgs/PoseWithCovariance pose',
    'vision_msgs/msg/BoundingBox3D': 'geometry_msgs/Pose center\ngeometry_msgs/Vector3 size',
    'vision_msgs/msg/Detection3D': 'std_msgs/Header header\nvision_msgs/ObjectHypothesisWithPose[] results\nvision_msgs/BoundingBox3D bbox\nstring id',
    'vision_msgs/msg/Detection3DArray': 'std_msgs/Header header\nvision_msgs/Detection3D[] detections',
}
for name, text in vision.items():
    store.register(get_types_from_msg(text, name))
def plain(v):
    if hasattr(v, '__dataclass_fields__'):
        return {k: plain(getattr(v, k)) for k in v.__dataclass_fields__ if k != '__msgtype__'}
    if hasattr(v, 'tolist'):
        return v.tolist()
    if isinstance(v, (list, tuple)):
        return [plain(x) for x in v]
    return v
out = {}
for line in sys.stdin:
    name, hexs = line.split()
    out[name] = plain(store.deserialize_cdr(bytes.fromhex(hexs), name))
print(json.dumps(out))
"#;
    let mut child = Command::new("python3")
        .args(["-c", script])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("python3 with rosbags (.ci/test installs it)");
    {
        use std::io::Write;
        let mut stdin = child.stdin.take().unwrap();
        for (name, hex) in &cases {
            writeln!(stdin, "{name} {hex}").unwrap();
        }
    }
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let js = &v["sensor_msgs/msg/JointState"];
    assert_eq!(js["header"]["stamp"]["nanosec"], 123_456_789);
    assert_eq!(js["header"]["frame_id"], "world");
    assert_eq!(js["name"], serde_json::json!(["neck_nod", "jaw"]));
    assert_eq!(js["position"], serde_json::json!([0.25, -0.5]));
    assert_eq!(
        v["sensor_msgs/msg/Image"]["data"],
        serde_json::json!([1, 2, 3, 4, 5, 6])
    );
    assert_eq!(v["sensor_msgs/msg/Image"]["step"], 6);
    assert_eq!(v["sensor_msgs/msg/CameraInfo"]["k"][2], 319.5);
    assert_eq!(
        v["sensor_msgs/msg/CameraInfo"]["distortion_model"],
        "plumb_bob"
    );
    let tr = &v["trajectory_msgs/msg/JointTrajectory"];
    assert_eq!(tr["points"][0]["positions"], serde_json::json!([0.125]));
    assert_eq!(tr["points"][0]["time_from_start"]["nanosec"], 33_333_333);
    assert_eq!(v["geometry_msgs/msg/PointStamped"]["point"]["z"], -3.5);
    assert_eq!(
        v["std_msgs/msg/String"]["data"],
        "wait -> catch (ball_incoming)"
    );
    let det = &v["vision_msgs/msg/Detection3DArray"]["detections"];
    assert_eq!(det[0]["results"][0]["hypothesis"]["class_id"], "red");
    assert_eq!(det[0]["results"][0]["pose"]["pose"]["position"]["z"], 1.125);
    assert_eq!(det[1]["id"], "head");
}

#[test]
fn perception_on_the_camera_s_host_drives_the_show_on_another_over_a_link() {
    // Two hosts: two network namespaces joined by a veth pair; the camera
    // host's clock runs 2 s ahead (libfaketime: namespaces share the wall
    // clock), as an unsynchronised host's would.
    let dir = tempfile::tempdir().unwrap();
    let seq = recorded(dir.path(), &["--throws", "2", "--seed", "2"]);
    let faketime = [
        "/usr/lib/x86_64-linux-gnu/faketime/libfaketime.so.1",
        "/usr/lib/faketime/libfaketime.so.1",
    ]
    .into_iter()
    .find(|p| Path::new(p).exists())
    .expect("libfaketime (Debian's faketime): .ci/test installs it");
    let id = std::process::id();
    let script = format!(
        r#"set -e
A=skyA{id}; B=skyB{id}
ip netns add $A; ip netns add $B
trap 'ip netns del $A; ip netns del $B' EXIT
ip link add vA{id} netns $A type veth peer name vB{id} netns $B
ip -n $A addr add 10.77.0.1/24 dev vA{id}; ip -n $B addr add 10.77.0.2/24 dev vB{id}
for n in $A:vA{id} $B:vB{id}; do ns=${{n%%:*}}; dev=${{n##*:}}; ip -n $ns link set lo up; ip -n $ns link set $dev up; ip -n $ns link set $dev multicast on; ip -n $ns route add 224.0.0.0/4 dev $dev; done
set +e
ip netns exec $A env FAKETIME=+2s FAKETIME_DONT_FAKE_MONOTONIC=1 LD_PRELOAD={faketime} SKYSHOW_DDS_INTERFACE=vA{id} "$SKYSHOW" perceive {seq} --publish ros2 > /dev/null 2> {dir}/perceive.err &
P=$!
ip netns exec $B env SKYSHOW_DDS_INTERFACE=vB{id} timeout 60 "$SKYSHOW" run shows/catch.yaml --camera ros2-observations --output log:{dir}/run.jsonl --max-s 10 --no-reload --no-record --no-realtime
echo "skyshow exit $?"
wait $P
echo "perceive exit $?"
"#,
        seq = seq.display(),
        dir = dir.path().display(),
    );
    let out = Command::new("bash")
        .args(["-c", &script])
        .current_dir(repo())
        .env("SKYSHOW", env!("CARGO_BIN_EXE_skyshow"))
        .env_remove("ROS_DOMAIN_ID")
        .output()
        .unwrap();
    let console = text(&out.stdout);
    let perceive = std::fs::read_to_string(dir.path().join("perceive.err")).unwrap_or_default();
    assert!(
        console.contains("skyshow exit 0"),
        "{console}\n{}\n{perceive}",
        text(&out.stderr)
    );
    assert!(console.contains("perceive exit 0"), "{console}\n{perceive}");
    assert!(
        console.contains("another host's perception over ROS 2"),
        "{console}"
    );
    // The offset is measured and said: 2 s, less the link's latency.
    let said = console
        .lines()
        .find(|l| {
            l.contains("the perception host's stamps run") && l.contains("ahead of this clock")
        })
        .unwrap_or_else(|| panic!("{console}"));
    let secs: f64 = said
        .split("stamps run ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap();
    assert!((1.7..=2.01).contains(&secs), "{said}");
    // The balls seen on the camera's host reached the show.
    assert!(
        console.contains("wait -> catch (ball_incoming)"),
        "{console}"
    );
}

#[test]
fn a_forged_fragment_size_costs_memory_but_not_the_show() {
    // RustDDS allocates a fragmented sample at the size its first fragment
    // claims, before anything checks it (docs/ROS2.md, "Trust"): one
    // forged 1 KB packet claiming 256 MiB. The run must go on ticking and
    // end at rest; what it costs in memory is printed and bounded by the
    // claim.
    let dir = tempfile::tempdir().unwrap();
    let script = format!(
        r#""$SKYSHOW" run shows/catch.yaml --output sim,ros2 --max-s 8 --no-reload --no-record --no-realtime > {dir}/run.out 2>&1 &
P=$!
echo "pid $P"
sleep 3
echo "before $(grep VmRSS /proc/$P/status | tr -s ' ' | cut -d' ' -f2)"
python3 {forge} datafrag 268435456 1 > /dev/null
sleep 1.5
echo "after $(grep VmRSS /proc/$P/status | tr -s ' ' | cut -d' ' -f2)"
wait $P
echo "skyshow exit $?"
"#,
        dir = dir.path().display(),
        forge = repo().join("tests/python/ros2_forge.py").display(),
    );
    let out = in_private_network(&script);
    let console = text(&out.stdout);
    let run = std::fs::read_to_string(dir.path().join("run.out")).unwrap_or_default();
    let kb = |what: &str| -> u64 {
        console
            .lines()
            .find_map(|l| l.strip_prefix(what))
            .and_then(|v| v.trim().parse().ok())
            .unwrap_or_else(|| panic!("{what}: {console}"))
    };
    let (before, after) = (kb("before "), kb("after "));
    eprintln!("a forged 256 MiB fragment: skyshow's memory {before} kB -> {after} kB");
    assert!(console.contains("skyshow exit 0"), "{console}\n{run}");
    assert!(run.contains("at rest after"), "{run}");
    // The loop kept its rate through it.
    let missed: u64 = run
        .split(" ticks, ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or(u64::MAX);
    // (The allocation runs on RustDDS's thread, not the loop's; a loaded
    // machine may still make it miss a few.)
    assert!(missed <= 15, "{run}");
    assert!(after < before + 2 * 262_144, "{before} -> {after} kB");
}
