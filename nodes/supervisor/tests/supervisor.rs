//! Schedules, the run summary and the recorder's stamp/dedup rules.

use toddler_msgs::cdr::to_cdr;
use toddler_msgs::ros::{Header, JointState, StringMsg, TFMessage, Time, TransformStamped};
use toddler_supervisor::SupervisorConfig;
use toddler_supervisor::recording::{Dedup, TOPICS, stamp_ns};
use toddler_supervisor::schedule::{Position, Schedule};
use toddler_supervisor::summary::{EpisodeRow, RunSummary};

#[test]
fn slope_schedules_parse_ranges_and_lists() {
    let s = Schedule::parse_slopes("0.01:0.08:0.01").unwrap();
    assert_eq!(s, vec![0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08]);
    assert_eq!(
        Schedule::parse_slopes("-0.01:-0.03:-0.01").unwrap(),
        vec![-0.01, -0.02, -0.03]
    );
    assert_eq!(Schedule::parse_slopes("0, 0.02,-0.03").unwrap(), vec![0.0, 0.02, -0.03]);
    // No -0 (shown as "-0.0") from a range that ends at 0, nor from "-0".
    for text in ["0.3:0:-0.1", "-0"] {
        let last = *Schedule::parse_slopes(text).unwrap().last().unwrap();
        assert!(last == 0.0 && last.is_sign_positive(), "{text}: {last:?}");
    }
    assert!(
        Schedule::parse_slopes("0.01:0.08:-0.01")
            .unwrap_err()
            .contains("never reaches")
    );
    assert!(
        Schedule::parse_slopes("abc")
            .unwrap_err()
            .contains("not a finite number")
    );
    assert!(Schedule::parse_slopes("0.9").unwrap_err().contains("outside"));
    for non_finite in ["nan", "0,NaN", "0:inf:0.1", "0:0.5:nan"] {
        assert!(
            Schedule::parse_slopes(non_finite)
                .unwrap_err()
                .contains("not a finite number"),
            "{non_finite}"
        );
    }
    // A step that would list billions of slopes is refused, not allocated.
    for tiny in ["0:0.5:1e-300", "0:0.5:1e-13"] {
        assert!(
            Schedule::parse_slopes(tiny).unwrap_err().contains("more than 10000"),
            "{tiny}"
        );
    }
    assert_eq!(Schedule::parse_slopes("0:0.5:0.0001").unwrap().len(), 5001);
}

#[test]
fn schedule_advances_by_count_or_convergence_and_stops_at_the_cap() {
    let sch = Schedule {
        slopes: vec![0.01, 0.02],
        episodes_per_slope: 2,
        advance_on_convergence: true,
        max_episodes: 10,
    };
    let mut pos = Position::default();
    assert_eq!(sch.next_slope(&pos), Some(0.01));
    sch.advance(&mut pos, false);
    assert_eq!(sch.next_slope(&pos), Some(0.01));
    sch.advance(&mut pos, false);
    assert_eq!(sch.next_slope(&pos), Some(0.02));
    sch.advance(&mut pos, true);
    assert_eq!(sch.next_slope(&pos), None, "converged on the last slope: run over");
    let capped = Schedule {
        slopes: vec![0.0],
        episodes_per_slope: 0,
        advance_on_convergence: false,
        max_episodes: 3,
    };
    let mut pos = Position::default();
    for _ in 0..3 {
        assert_eq!(capped.next_slope(&pos), Some(0.0));
        capped.advance(&mut pos, false);
    }
    assert_eq!(capped.next_slope(&pos), None);
    assert!(
        capped.unvisited_at_cap(&pos).is_empty(),
        "a one-slope run ends at its cap"
    );
}

/// `learn.sh --help`'s experiment 2 with the default cap of 100: 20 episodes
/// on each of 8 slopes do not fit, and the supervisor names the 3 left out.
#[test]
fn the_episode_cap_names_the_slopes_it_left_out() {
    let sch = Schedule {
        slopes: (1..=8).map(|i| f64::from(i) / 100.0).collect(),
        episodes_per_slope: 20,
        advance_on_convergence: true,
        max_episodes: 100,
    };
    let mut pos = Position::default();
    while sch.next_slope(&pos).is_some() {
        assert!(sch.unvisited_at_cap(&pos).is_empty(), "before the end");
        sch.advance(&mut pos, false);
    }
    assert_eq!(sch.unvisited_at_cap(&pos), &[0.06, 0.07, 0.08]);
    // Cut in the middle of a slope: that one was visited.
    let short = Schedule {
        max_episodes: 90,
        ..sch.clone()
    };
    let mut pos = Position::default();
    while short.next_slope(&pos).is_some() {
        short.advance(&mut pos, false);
    }
    assert_eq!(short.unvisited_at_cap(&pos), &[0.06, 0.07, 0.08]);
    // The schedule ends before the cap: nothing left out.
    let long = Schedule {
        max_episodes: 1000,
        ..sch
    };
    let mut pos = Position::default();
    while long.next_slope(&pos).is_some() {
        long.advance(&mut pos, false);
    }
    assert!(long.unvisited_at_cap(&pos).is_empty());
}

#[test]
fn stamps_come_from_the_serialised_header() {
    let t = Time {
        sec: 12,
        nanosec: 340_000_000,
    };
    let js = JointState {
        header: Header::new(t, "x"),
        ..Default::default()
    };
    assert_eq!(
        stamp_ns("sensor_msgs/msg/JointState", &to_cdr(&js)),
        Some(12_340_000_000)
    );
    assert_eq!(stamp_ns("rosgraph_msgs/msg/Clock", &to_cdr(&t)), Some(12_340_000_000));
    let tf = TFMessage {
        transforms: vec![TransformStamped {
            header: Header::new(t, "torso"),
            ..Default::default()
        }],
    };
    assert_eq!(stamp_ns("tf2_msgs/msg/TFMessage", &to_cdr(&tf)), Some(12_340_000_000));
    assert_eq!(stamp_ns("tf2_msgs/msg/TFMessage", &to_cdr(&TFMessage::default())), None);
    assert_eq!(stamp_ns("std_msgs/msg/String", &to_cdr(&StringMsg::default())), None);
    assert_eq!(stamp_ns("sensor_msgs/msg/JointState", &[0, 1, 0, 0, 1]), None);
}

#[test]
fn every_recorded_type_has_a_schema() {
    for t in TOPICS {
        toddler_msgs::definition::schema_text(t.type_name).unwrap();
    }
}

#[test]
fn dedup_keeps_the_first_copy_of_each_stamp() {
    let mut d = Dedup::default();
    assert!(d.is_new("imu", 0));
    assert!(!d.is_new("imu", 0), "re-send of step 0");
    assert!(d.is_new("joint_states", 0), "topics are independent");
    assert!(d.is_new("imu", 10));
    assert!(!d.is_new("imu", 0), "late copy");
    assert_eq!((d.kept("imu"), d.kept("joint_states"), d.kept("tf")), (2, 1, 0));
    d.clear(500);
    assert_eq!(d.kept("imu"), 0);
    // A retry keeps its episode's stamps (start 500): a late sample of the
    // aborted attempt, stamped later, is not taken for the retry's first,
    // which would make every step up to it look like a copy.
    assert!(!d.is_new("imu", 900), "not the episode's first step");
    assert!(d.is_new("imu", 500), "the first step");
    assert!(d.is_new("imu", 510));
    assert_eq!(d.newest("imu"), Some(510));
}

#[test]
fn dedup_takes_an_event_once_per_attempt() {
    let mut d = Dedup::default();
    d.clear(500);
    assert!(d.is_new_event("policy", b"decision 2"));
    assert!(!d.is_new_event("policy", b"decision 2"), "the same decision again");
    assert!(
        d.is_new_event("episode_summary", b"decision 2"),
        "topics are independent"
    );
    assert!(d.is_new_event("policy", b"decision 2, retried"));
    d.clear(500);
    assert!(d.is_new_event("policy", b"decision 2"), "a new attempt");
}

#[test]
fn a_completed_run_names_what_ended_it() {
    let row: EpisodeRow = serde_json::from_str(
        r#"{"episode":16,"seed":1,"slope":0.0,"steps":100,"end_reason":"time_limit","fell":false,
            "distance":0.1,"stability":4.0,"ar":4.0,"gar":4.0,"accepted":false,"decision":"ar_not_above_gar",
            "theta":[0,0,0,0,3,3,0,0,0],"updates":2,"converged":true,"episode_cap_reached":false,
            "wall_secs":1.0,"bag":"episode_0016.mcap"}"#,
    )
    .unwrap();
    let ended = |r: &EpisodeRow, capped| EpisodeRow::run_ended_by(Some(r), capped);
    assert_eq!(
        ended(&row, false),
        "the learner converged in episode 16 on the last slope"
    );
    assert_eq!(ended(&row, true), "its episode cap");
    let capped = EpisodeRow {
        converged: false,
        episode_cap_reached: true,
        ..row.clone()
    };
    assert!(
        ended(&capped, false).contains("max_episodes"),
        "{}",
        ended(&capped, false)
    );
    let schedule = EpisodeRow {
        converged: false,
        ..row
    };
    assert_eq!(ended(&schedule, false), "the end of its slope schedule");
}

#[test]
fn run_summary_appends_and_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let row = |e| EpisodeRow {
        episode: e,
        seed: 7,
        slope: 0.0,
        steps: 3000,
        end_reason: "time_limit".into(),
        fell: false,
        distance: 0.5,
        stability: 4.0,
        ar: 4.5,
        gar: 4.4,
        accepted: true,
        decision: "accepted".into(),
        // Read back bit for bit: a resumed run's θ at start comes from here.
        // The third is a value serde_json's default float parser reads 1 ULP
        // off (it showed in a resumed run's theta_start metadata).
        theta: vec![
            -0.0012635040385347402,
            0.1 + 0.2,
            -0.00023227943405047935,
            1.4593762590616673e-6,
            3.0015327117148347,
            f64::MIN_POSITIVE,
            0.025069511664291833,
            5e-324,
            1427260.8409858244,
        ],
        updates: 1,
        converged: false,
        episode_cap_reached: false,
        wall_secs: 1.0,
        bag: format!("episode_{e:04}.mcap"),
    };
    {
        let (mut s, rows) = RunSummary::open(dir.path()).unwrap();
        assert!(rows.is_empty());
        s.append(&row(0)).unwrap();
        s.append(&row(1)).unwrap();
    }
    let (_, rows) = RunSummary::open(dir.path()).unwrap();
    assert_eq!(rows, vec![row(0), row(1)]);
    let bits = |r: &EpisodeRow| r.theta.iter().map(|t| t.to_bits()).collect::<Vec<u64>>();
    assert_eq!(bits(&rows[1]), bits(&row(1)), "θ bit for bit");

    // A row from before `stability` and `episode_cap_reached` existed still reads.
    let mut old = serde_json::to_value(row(2)).unwrap();
    for field in ["stability", "episode_cap_reached"] {
        old.as_object_mut().unwrap().remove(field);
    }
    std::fs::write(dir.path().join(RunSummary::FILE), format!("{old}\n")).unwrap();
    let (_, rows) = RunSummary::open(dir.path()).unwrap();
    assert_eq!(
        rows,
        vec![EpisodeRow {
            stability: 0.0,
            ..row(2)
        }]
    );

    // The first episode of a task has no GAR (NaN, written as JSON null); an
    // aborted episode may have no AR or distance either. Such rows read back.
    std::fs::remove_file(dir.path().join(RunSummary::FILE)).unwrap();
    {
        let (mut s, _) = RunSummary::open(dir.path()).unwrap();
        s.append(&EpisodeRow {
            gar: f64::NAN,
            ar: f64::NAN,
            distance: f64::NAN,
            stability: f64::NAN,
            ..row(0)
        })
        .unwrap();
        s.append(&row(1)).unwrap();
    }
    let text = std::fs::read_to_string(dir.path().join(RunSummary::FILE)).unwrap();
    assert!(text.lines().next().unwrap().contains(r#""gar":null"#), "{text}");
    let (_, rows) = RunSummary::open(dir.path()).unwrap();
    assert_eq!(rows.len(), 2);
    for v in [rows[0].gar, rows[0].ar, rows[0].distance, rows[0].stability] {
        assert!(v.is_nan(), "{:?}", rows[0]);
    }
    assert_eq!(rows[1], row(1));

    // An until-converged schedule moves on when the learner's cap stops it, too.
    let until = Schedule {
        slopes: vec![0.01, 0.02],
        episodes_per_slope: 0,
        advance_on_convergence: true,
        max_episodes: 100,
    };
    let mut pos = Position::default();
    for (converged, episode_cap_reached, next) in [
        (false, false, Some(0.01)),
        (false, true, Some(0.02)),
        (true, false, None),
    ] {
        let r = EpisodeRow {
            converged,
            episode_cap_reached,
            ..row(pos.done)
        };
        until.advance(&mut pos, r.learning_done());
        assert_eq!(until.next_slope(&pos), next, "after {r:?}");
    }
    std::fs::write(dir.path().join(RunSummary::FILE), "{not json}\n").unwrap();
    let err = RunSummary::open(dir.path()).err().unwrap();
    assert!(err.contains("summary.jsonl:1"), "{err}");

    // What a crash in the middle of an append leaves: a whole row without its
    // newline gets one; a partial row is cut off (its episode runs again).
    let path = dir.path().join(RunSummary::FILE);
    let line = |e: u32| format!("{}\n", serde_json::to_string(&row(e)).unwrap());
    let two = format!("{}{}", line(0), line(1));
    for (tail, kept) in [
        (line(2).trim_end().to_string(), 3),
        (line(2)[..100].to_string(), 2),
        (String::new(), 2),
    ] {
        std::fs::write(&path, format!("{two}{tail}")).unwrap();
        {
            let (mut s, rows) = RunSummary::open(dir.path()).unwrap();
            assert_eq!(rows.len(), kept, "tail {tail:?}");
            assert_eq!(
                std::fs::read_to_string(&path).unwrap(),
                format!("{two}{tail}"),
                "open changes nothing"
            );
            s.repair().unwrap();
            s.append(&row(kept as u32)).unwrap();
        }
        let (_, rows) = RunSummary::open(dir.path()).unwrap();
        assert_eq!(rows, (0..=kept as u32).map(row).collect::<Vec<_>>(), "tail {tail:?}");
        assert!(std::fs::read_to_string(&path).unwrap().ends_with("}\n"));
    }
}

#[test]
fn the_run_line_says_the_settings_in_effect() {
    let mut cfg = SupervisorConfig {
        run_id: "seed3".into(),
        bags_dir: "bags".into(),
        seed: 3,
        schedule: Schedule {
            slopes: vec![0.0],
            episodes_per_slope: 0,
            advance_on_convergence: true,
            max_episodes: 20,
        },
        episode_secs: 5.0,
        control_period: 0.01,
        friction: 1.0,
        record: true,
        episode_timeout: 10.0,
        progress: false,
    };
    assert_eq!(
        cfg.describe(),
        "run seed3: seed 3, at most 20 episodes of 5 s (500 steps of 0.01 s), slope 0, friction 1, recorded"
    );
    cfg.schedule.episodes_per_slope = 1;
    cfg.schedule.max_episodes = 1;
    assert!(
        cfg.describe()
            .contains("at most 1 episode of 5 s (500 steps of 0.01 s), slope 0, at most 1 episode on it,"),
        "{}",
        cfg.describe()
    );
    cfg.schedule.max_episodes = 20;
    cfg.schedule.slopes = vec![0.01, 0.02];
    cfg.schedule.episodes_per_slope = 10;
    cfg.record = false;
    assert_eq!(
        cfg.describe(),
        "run seed3: seed 3, at most 20 episodes of 5 s (500 steps of 0.01 s), slopes [0.01, 0.02], \
         at most 10 episodes on each, friction 1, not recorded"
    );
    cfg.schedule.slopes = Schedule::parse_slopes("0.01:0.08:0.01").unwrap();
    cfg.schedule.episodes_per_slope = 0;
    assert!(
        cfg.describe()
            .contains("8 slopes from 0.01 to 0.08, each until the learner stops learning on it,"),
        "{}",
        cfg.describe()
    );
}

#[test]
fn parameters_that_would_misplace_the_run_are_refused() {
    let config = |args: &[&str]| {
        let args = toddler_kit::args::RosArgs::parse(args.iter().copied()).unwrap();
        let params = toddler_kit::params::Params::resolve(SupervisorConfig::decls(), "/supervisor", &args).unwrap();
        SupervisorConfig::from_params(&params).map(|c| c.run_dir())
    };
    assert_eq!(
        config(&["--ros-args", "-p", "seed:=4"]).unwrap(),
        std::path::Path::new("bags/seed4")
    );
    assert_eq!(
        config(&["--ros-args", "-p", "bags_dir:=.", "-p", "run_id:=r2"]).unwrap(),
        std::path::Path::new("./r2")
    );
    // Empty would be the working directory, where the learner's empty
    // run_dir is bags/seed<seed>.
    let e = config(&["--ros-args", "-p", "bags_dir:=''"]).unwrap_err().to_string();
    assert!(e.contains("'bags_dir' (from -p): empty"), "{e}");
    for id in ["a/b", ".hidden"] {
        let e = config(&["--ros-args", "-p", &format!("run_id:={id}")])
            .unwrap_err()
            .to_string();
        assert!(e.contains("plain directory name"), "{id}: {e}");
    }
}
