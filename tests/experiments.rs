//! The experiments as library calls (`skyshow::lab::experiments`): the
//! catch experiment takes the show's verdicts from its state tags, not its
//! state names; the reports serialise with today's keys.

use skyshow::lab::experiments::catch::{self, CatchSetup, Verdict};
use skyshow::lab::experiments::{arm_speed, catch::CatchOutcome};

use crate::util::{Sandbox, repo};

/// A short catch experiment on the show at `show`.
fn short_catch(show: &std::path::Path) -> CatchOutcome {
    let mut setup = CatchSetup::new(show, 8, 3);
    setup.interval_s = 3.0;
    catch::run(&setup).expect("the catch experiment runs")
}

#[test]
fn renamed_but_tagged_miss_states_give_the_same_verdicts() {
    let original = Sandbox::new();
    let renamed = Sandbox::new();
    let p = renamed.show();
    let mut text = std::fs::read_to_string(&p).unwrap();
    // The miss states and the throw back under other names, their tags kept.
    for (from, to) in [
        ("  missed_behind:\n", "  looked_back:\n"),
        ("to: missed_behind}", "to: looked_back}"),
        ("  missed:\n", "  dropped_it:\n"),
        ("to: missed}", "to: dropped_it}"),
        ("[missed, missed_behind]", "[dropped_it, looked_back]"),
        ("  throw:\n", "  toss_back:\n"),
        ("to: throw}", "to: toss_back}"),
    ] {
        assert!(text.contains(from), "catch.yaml has no `{from}`");
        text = text.replace(from, to);
    }
    std::fs::write(&p, &text).unwrap();
    let shown = skyshow::show::Show::load(&p).unwrap();
    assert_eq!(shown.states_tagged("miss"), ["dropped_it", "looked_back"]);
    assert_eq!(shown.states_tagged("caught"), ["toss_back"]);

    let a = short_catch(&original.show());
    let b = short_catch(&p);
    let verdicts = |o: &CatchOutcome| o.throws.iter().map(|t| t.verdict).collect::<Vec<_>>();
    assert_eq!(verdicts(&a), verdicts(&b));
    assert_eq!(a.report.miss_detection, b.report.miss_detection);
    // The verdicts are real ones, not every throw undecided.
    assert!(
        verdicts(&a).iter().any(|v| v.is_some()),
        "{:?}",
        verdicts(&a)
    );
    assert!(a.report.miss_detection.undecided < a.throws.len());

    // Untagged, the same states give no verdicts at all.
    let untagged = Sandbox::new();
    let p = untagged.show();
    let text = std::fs::read_to_string(&p)
        .unwrap()
        .replace("    tags: [miss]\n", "")
        .replace("    tags: [caught]\n", "");
    std::fs::write(&p, text).unwrap();
    let c = short_catch(&p);
    assert!(c.throws.iter().all(|t| t.verdict.is_none()));
    assert_eq!(c.report.miss_detection.undecided, c.throws.len());
    assert_eq!(
        verdicts(&a)
            .iter()
            .filter(|v| **v == Some(Verdict::Missed))
            .count()
            + verdicts(&a)
                .iter()
                .filter(|v| **v == Some(Verdict::Caught))
                .count()
            + a.report.miss_detection.undecided,
        a.throws.len()
    );
}

#[test]
fn a_report_serialises_with_its_keys_in_order() {
    let report = arm_speed::run(&arm_speed::ArmSpeedSetup {
        figure: repo().join("shows/figures/sky.yaml"),
        samples: 50,
        seed: 1,
    })
    .unwrap();
    let text = serde_json::to_string(&report).unwrap();
    let keys = [
        "\"catching_moves_mps\":{\"samples\":50,\"median\":",
        "\"p90\":",
        "\"max\":",
        "\"throwing_arc_mps\":",
        "\"hand_speed_cap_mps\":",
    ];
    let mut at = 0;
    for k in keys {
        let i = text[at..]
            .find(k)
            .unwrap_or_else(|| panic!("{k} in {text}"));
        at += i + k.len();
    }
}

#[test]
fn every_save_style_reloads_even_with_the_cores_busy() {
    use skyshow::lab::experiments::reload::{ReloadSetup, SaveStyle, run};
    for style in [
        SaveStyle::Rename,
        SaveStyle::InPlace,
        SaveStyle::Vim,
        SaveStyle::TwoPart,
    ] {
        let r = run(&ReloadSetup {
            show: crate::util::repo().join("shows/catch.yaml"),
            edits: 3,
            style,
            hog: 2,
        })
        .unwrap_or_else(|e| panic!("{style:?}: {e}"));
        assert_eq!((r.edits, r.hog_threads), (3, 2));
        // Timings are recorded in docs/BENCHMARKS.md, not asserted here.
        assert!(r.save_to_ready_ms.max > 0.0);
        // Live is a tick boundary after ready: never before it.
        assert!(r.save_to_live_ms.median >= r.save_to_ready_ms.median);
        assert!(r.save_to_live_ms.max >= r.save_to_ready_ms.max);
    }
}
