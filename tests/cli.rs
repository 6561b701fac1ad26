//! The `skyshow` command as a user runs it.

use std::process::Command;

use crate::util::repo;

fn skyshow() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_skyshow"));
    c.current_dir(repo());
    c
}

#[test]
fn sim_prints_one_json_line_per_throw() {
    let out = skyshow()
        .args([
            "sim",
            "--throws",
            "4",
            "--seed",
            "2",
            "--profile",
            "expert",
            "--fast",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let rows: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), 4);
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r["throw"], i);
        let t = r["flight_time_s"].as_f64().unwrap();
        assert!((0.45..1.0).contains(&t), "flight {t}");
        assert!(r["release_mps"].as_array().unwrap().len() == 3);
        assert!(r["plane"]["x_m"].is_f64());
    }
}

#[test]
fn sim_in_real_time_reports_its_predictions_on_the_worlds_clock() {
    // Before: the predicted crossing was in engine time beside the world's
    // time, 0.14-0.2 s early and different on every run.
    let out = skyshow()
        .args(["sim", "--throws", "2", "--seed", "3", "--interval-s", "1.5"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let mut checked = 0;
    for line in text.lines() {
        let r: serde_json::Value = serde_json::from_str(line).unwrap();
        let (Some(p), Some(t)) = (
            r["predicted"]["t_catch_s"].as_f64(),
            r["plane"]["t_s"].as_f64(),
        ) else {
            continue;
        };
        assert!(
            (p - t).abs() < 0.03,
            "predicted {p} s, crossed at {t} s: {line}"
        );
        checked += 1;
    }
    assert!(checked >= 1, "{text}");
}

#[test]
fn same_seed_same_throws() {
    let run = || {
        skyshow()
            .args(["sim", "--throws", "3", "--seed", "5", "--fast"])
            .output()
            .unwrap()
            .stdout
    };
    assert_eq!(run(), run());
}

#[test]
fn a_broken_figure_file_is_reported_with_its_position() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo().join("shows/figures/sky.yaml")).unwrap();
    let broken = text.replacen("max_velocity_rad_s: 3.0", "max_velocity_rad_s: -3.0", 1);
    let path = dir.path().join("sky.yaml");
    std::fs::write(&path, &broken).unwrap();
    let out = skyshow()
        .args(["sim", "--throws", "1", "--fast", "--figure"])
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    let line = broken.lines().position(|l| l.contains("-3.0")).unwrap() + 1;
    let col = broken
        .lines()
        .nth(line - 1)
        .unwrap()
        .find("max_velocity_rad_s")
        .unwrap()
        + 1;
    assert!(
        err.contains(&format!(
            "{}:{line}:{col}: error: `joints[0].max_velocity_rad_s` must be more than 0 and at most 50 rad/s, got -3",
            path.display()
        )),
        "{err}"
    );
}

#[test]
fn the_committed_schemas_are_current() {
    for kind in [
        "figure",
        "perception",
        "show",
        "animation",
        "scenario",
        "camera",
        "patch",
    ] {
        let out = skyshow().args(["schema", kind]).output().unwrap();
        assert!(out.status.success());
        let committed =
            std::fs::read_to_string(repo().join(format!("docs/schema/{kind}.schema.json")))
                .unwrap();
        assert!(
            String::from_utf8(out.stdout).unwrap() == committed,
            "regenerate with: skyshow schema {kind} > docs/schema/{kind}.schema.json"
        );
    }
}

#[test]
fn record_sim_then_perceive_prints_a_json_line_per_frame() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    let out = skyshow()
        .args(["record-sim"])
        .arg(&seq)
        .args(["--throws", "1", "--seed", "4", "--interval-s", "1.0"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let frames = std::fs::read_to_string(seq.join("frames.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert!(frames > 30, "{frames} frames");
    let out = skyshow()
        .arg("perceive")
        .arg(&seq)
        .args(["--colors", "red"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let rows: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), frames);
    let with_ball = rows
        .iter()
        .filter(|r| !r["balls"].as_array().unwrap().is_empty())
        .count();
    assert!(
        with_ball >= 10,
        "the ball was seen in only {with_ball} frames"
    );
    let first = rows
        .iter()
        .find(|r| !r["balls"].as_array().unwrap().is_empty())
        .unwrap();
    assert!(first["t_s"].is_f64());
    assert_eq!(first["balls"][0]["color"], "red");
    assert!(first["balls"][0]["radius_px"].as_f64().unwrap() > 3.0);
    assert!(first["head"].is_null(), "the simulated head has no face");
    // An unknown colour and a missing folder are errors that say so.
    let out = skyshow()
        .arg("perceive")
        .arg(&seq)
        .args(["--colors", "purple"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown colour `purple`"));
    let out = skyshow()
        .arg("perceive")
        .arg(dir.path().join("none"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("none: not a folder"));
}
