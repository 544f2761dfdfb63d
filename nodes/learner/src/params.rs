//! The `learner` node's ROS parameters and their mapping onto [`LearnerConfig`].
//!
//! The preset picks every structural choice (CPG forms, step rule, GAR window);
//! the other parameters set numbers on top of it. Parameters whose meaning differs
//! between the presets (`fast_half`, `output_directions`, `knee_channel`,
//! `roll_mode`, `roll_gains`, `step_rule`, `step_decay`, `gar_window`,
//! `ar_horizon`) default to "the preset's" (`""`, `[]`, `-1`), so
//! `-p preset:=paper` alone gives the paper's configuration and each of the
//! paper's forms can also be chosen alone. Every other default equals the value
//! both presets share.
//!
//! A resumed run must be started with the same parameters: the checkpoint stores
//! the configuration and the seed, and a difference stops the node naming the
//! field (see `crate::checkpoint`).

use std::path::PathBuf;

use crate::LearnerConfig;
use crate::actor::N_THETA;
use crate::config::{ArHorizon, Directions, FastHalf, KneeChannel, ReturnKind, RollMode, SlopeChange, StepRule};
use crate::limits::JointLimits;
use toddler_kit::KitError;
use toddler_kit::params::{ParamDecl, Params};

/// What the node runs with.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeConfig {
    pub learner: LearnerConfig,
    pub seed: u64,
    pub run_dir: PathBuf,
    /// The limits the commands are saturated to (`urdf_file`'s).
    pub limits: JointLimits,
}

/// Every parameter of the node, with its description (what `ros2 param describe`
/// would show).
pub fn decls() -> Vec<ParamDecl> {
    let d = LearnerConfig::default();
    vec![
        // A lockstep node waits for its samples on its main thread.
        toddler_kit::inline_event_loop_decl(true),
        toddler_kit::sched::sched_slice_decl(),
        ParamDecl::integer(
            "seed",
            1,
            "Seed of the learner's random stream (exploration noise). A resumed run continues the \
             checkpoint's stream and must be started with the same seed.",
        )
        .int_range(0, i64::MAX),
        ParamDecl::string(
            "run_dir",
            "",
            "Run directory. learner_checkpoint.json is written there (atomically) after every episode and \
             resumed from at start; a corrupt or mismatched checkpoint stops the node. Empty: bags/seed<seed>, \
             the supervisor's default run directory.",
        ),
        ParamDecl::string(
            "urdf_file",
            "",
            "Robot model whose joint limits the commands are saturated to (nao_sim rejects a command outside \
             them); empty = the built-in sim/urdf/nao.urdf. Give nao_sim the same file (a /** section).",
        ),
        ParamDecl::string(
            "preset",
            "stepping",
            "stepping: the measured configuration that steps (SPEC 10: Eq. 3 per the text, Appendix A.1 signs, \
             swing-half knee, lateral-sway roll) with the normalised natural step and a 10-evaluation GAR. \
             paper: the forms as printed in Li, Lowe & Ziemke 2013 (Eq. 3 as printed, A.2 signs, knee τE+τF, \
             mirrored roll, θ += 0.01·w, GAR over all history).",
        ),
        ParamDecl::double_array(
            "theta_init",
            &d.actor.initial_theta,
            "Starting θ = [θ1..θ6, θp1, θp2, θ9], 9 values (paper: 0 except θ5 = θ6 = 3): the actor's eight \
             in [-100, 100], the critic's θ9 in [-1e12, 1e12] (a learned run's is ~1e5-1e6). Used by a fresh \
             run; a resumed run continues from the checkpoint's θ.",
        )
        .range(-THETA9_LIMIT, THETA9_LIMIT),
        ParamDecl::string(
            "step_rule",
            "",
            "How θ moves along the natural gradient w on an accepted update: '' = the preset's (stepping: \
             normalised, paper: alpha); normalised: θ += step_epsilon·w/√(wᵀF̄w) (invariant to the reward's \
             scale); alpha: θ += step_alpha·w (Eq. 25); capped: θ += clip(step_alpha·w, ±step_cap).",
        ),
        ParamDecl::double("step_epsilon", 0.5, "ε of the normalised step (KL per update ≈ ε²/2)").range(1e-9, 100.0),
        ParamDecl::double("step_alpha", 0.01, "α of the alpha and capped steps (paper: 0.01)").range(1e-12, 1e9),
        ParamDecl::double("step_cap", 0.05, "Per-component bound of the capped step, rad").range(1e-9, 10.0),
        ParamDecl::double(
            "step_decay",
            -1.0,
            "Step × 1/(1 + updates/k) with k = step_decay; 0 = constant step; -1 = the preset's (stepping: 5, \
             paper: constant). A constant step suits tasks far from their optimum (uphill, SPEC 10.3)",
        )
        .range(-1.0, 1e9),
        ParamDecl::string(
            "return_mode",
            "sum",
            "Regression target R of an episode: sum (Σ γ^l r_l, Schema 1) or mean (Eq. 29's form, = AR)",
        ),
        ParamDecl::string(
            "ar_horizon",
            "",
            "AR averages the episode's rewards over: planned (the episode's max_steps; a fall costs the steps it \
             loses), lasted (the steps it lasted, the paper's form); \"\" = the preset's (stepping: planned)",
        ),
        ParamDecl::double("gamma", d.learning.gamma, "Discount γ of the return, (0, 1]").range(1e-6, 1.0),
        ParamDecl::integer(
            "gar_window",
            -1,
            "GAR over the last N evaluations; 0 = over all history (paper); -1 = the preset's (stepping: 10, \
             paper: all history)",
        )
        .int_range(-1, 1_000_000),
        ParamDecl::integer(
            "episodes_per_evaluation",
            d.learning.episodes_per_evaluation as i64,
            "Episodes per evaluated θ; the AR > GAR test uses their mean AR (paper: 1)",
        )
        .int_range(1, 10_000),
        ParamDecl::integer(
            "min_episodes",
            d.learning.min_episodes as i64,
            "No θ update before this many episodes are in the eNAC statistics: 10 = the regression's unknowns \
             (fewer give the pseudo-inverse's minimum-norm solution); the paper sets no minimum (1)",
        )
        .int_range(1, 1_000_000),
        ParamDecl::integer(
            "max_consecutive_failures",
            d.learning.max_consecutive_failures as i64,
            "K: converged after K consecutive evaluations that fail AR > GAR (θ frozen until the slope changes)",
        )
        .int_range(1, 1_000_000),
        ParamDecl::integer(
            "max_episodes",
            d.learning.max_episodes as i64,
            "Cap on learning episodes per task (slope); θ is frozen once it is reached",
        )
        .int_range(1, 100_000_000),
        ParamDecl::string(
            "slope_change",
            "new_task",
            "What a new slope does: new_task (convergence, GAR history, episode cap and step decay start again; \
             θ and the eNAC statistics carry over) or continue (one task per run: once converged, θ stays frozen)",
        ),
        ParamDecl::double(
            "forgetting",
            d.learning.forgetting,
            "eNAC statistics × λ before each new evaluation; 1 = all history (paper)",
        )
        .range(0.0, 1.0),
        ParamDecl::double_array(
            "sigma_feedback",
            &d.actor.sigma_feedback,
            "Exploration σ of the feedback terms U_E1, U_F1, U_E2, U_F2, U_E3, U_F3, drawn every control step \
             (6 values, or 1 for all; paper 0.02)",
        )
        .range(0.0, 10.0),
        ParamDecl::double_array(
            "sigma_posture",
            &d.actor.sigma_posture,
            "Exploration σ of the posture terms U_p1 (knee), U_p2 (ankle), drawn once per episode (2 values, or \
             1 for both; paper 0.05)",
        )
        .range(0.0, 10.0),
        ParamDecl::double(
            "omega_down_hz",
            d.cpg.hopf.omega_down_hz,
            "Hopf ω_down, Hz (ω_up = 5·ω_down); 1.2 Hz = 0.5 s CPG period (not in the paper, SPEC 10.1)",
        )
        .range(0.01, 20.0),
        ParamDecl::double(
            "output_strength",
            d.cpg.output_strength,
            "T of Eq. 9, rad of joint offset per unit of motorneuron output (not in the paper, SPEC 10.1)",
        )
        .range(0.0, 5.0),
        ParamDecl::double(
            "knee_gain",
            0.5,
            "Gain of the swing-half knee channel, rad per unit (knee_channel swing_half only; the paper's knee \
             has none)",
        )
        .range(0.0, 5.0),
        ParamDecl::string(
            "fast_half",
            "",
            "Which half of the Hopf cycle is 5× faster (SPEC 10 item 4): text (z rises fast, the paper's text), \
             printed (Eq. 3 as printed: z falls fast); '' = the preset's (stepping: text, paper: printed)",
        ),
        ParamDecl::string(
            "output_directions",
            "",
            "Signs of the hip and ankle outputs: a1 (Appendix A.1: T(τF − τE)), a2 (Appendix A.2 as printed: \
             T(τE − τF)); '' = the preset's (stepping: a1, paper: a2)",
        ),
        ParamDecl::string(
            "knee_channel",
            "",
            "The knee's CPG output: swing_half (knee_gain·max(0, τ_swing − τ_stance) + U_p1, flexes in swing), \
             paper_sum (Eq. 9 / A.2 as printed: T(τE + τF) + U_p1); '' = the preset's (stepping: swing_half, \
             paper: paper_sum)",
        ),
        ParamDecl::string(
            "roll_mode",
            "",
            "Roll joints: sway (both hip rolls g_h·d_hip, both ankle rolls g_a·d_hip), mirror (as printed: right \
             = −left); '' = the preset's (stepping: sway, paper: mirror)",
        ),
        ParamDecl::double_array(
            "roll_gains",
            &[],
            "[g_h, g_a], the hip and ankle roll gains, rad per unit of the sigmoid difference (not in the \
             paper); [] = the preset's (stepping: [-0.25, 0.25], paper: [0.25, 0.25])",
        )
        .range(-2.0, 2.0),
        ParamDecl::double(
            "control_period",
            d.cpg.control_period,
            "Control period, s: one sensor sample in, one command out (NAOqi DCM: 10 ms); a whole multiple \
             of the 1 ms integration step; must equal nao_sim's and the supervisor's (set all three in a /** \
             section)",
        )
        .range(0.001, 0.1),
        ParamDecl::double(
            "motorneuron_rate",
            d.cpg.motorneuron_rate,
            "ς of Eq. 5–8, read as a rate in 1/s (paper: ς = 10)",
        )
        .range(0.01, 1000.0),
        ParamDecl::double(
            "terminal_basis_scale",
            d.learning.terminal_basis_scale,
            "Scale of the terminal-state basis ψ = scale·F_end whose weight is θ9 (Appendix A.2: 0.1)",
        )
        .range(0.0, 100.0),
        ParamDecl::double(
            "ridge_diag",
            d.learning.ridge_diag,
            "Fisher ridge before the SVD pseudo-inverse: F + ridge_diag·diag(F) + ridge_identity·I",
        )
        .range(0.0, 1.0),
        ParamDecl::double("ridge_identity", d.learning.ridge_identity, "See ridge_diag").range(0.0, 1e6),
        ParamDecl::bool(
            "use_sim_time",
            false,
            "Take node time from /clock (/rosout records carry the system time either way, as rcutils stamps them). \
             Answers are stamped with their sample's stamp either way.",
        ),
    ]
}

/// 1 value broadcast to `N`, or exactly `N` values.
fn per_term<const N: usize>(p: &Params, name: &str) -> Result<[f64; N], KitError> {
    match p.double_array(name) {
        [v] => Ok([*v; N]),
        v if v.len() == N => Ok(v.try_into().expect("length checked")),
        v => Err(p.refuse(name, format!("{} values given, expected {N} (or 1 for all)", v.len()))),
    }
}

/// A string parameter naming one of `options`; `""` keeps `preset` where the
/// parameter has a preset's value.
fn choice<T: Copy>(p: &Params, name: &str, preset: Option<T>, options: &[(&str, T)]) -> Result<T, KitError> {
    let v = p.string(name);
    if let (Some(t), "") = (preset, v) {
        return Ok(t);
    }
    options.iter().find(|(n, _)| *n == v).map(|(_, t)| *t).ok_or_else(|| {
        let names: Vec<&str> = options.iter().map(|(n, _)| *n).collect();
        let preset = if preset.is_some() { "'' for the preset's, " } else { "" };
        p.refuse(
            name,
            format!("{v:?} is not allowed (allowed: {preset}{})", names.join(", ")),
        )
    })
}

/// Bounds of a starting θ: the actor's weights (θ1..θp2), and the critic's
/// θ9, which a learned run carries at ~1e5-1e6 (so its θ can seed a slope run).
const THETA_LIMIT: f64 = 100.0;
const THETA9_LIMIT: f64 = 1e12;

/// Builds the configuration from validated parameters; a bad combination is a
/// one-line error naming the parameter.
pub fn node_config(p: &Params) -> Result<NodeConfig, KitError> {
    let stepping: fn() -> LearnerConfig = LearnerConfig::default;
    let presets = [("stepping", stepping), ("paper", LearnerConfig::paper)];
    let mut c = choice(p, "preset", None, &presets)?();
    let theta = p.double_array("theta_init");
    if let Some((i, t)) = theta
        .iter()
        .take(N_THETA - 1)
        .enumerate()
        .find(|(_, t)| t.abs() > THETA_LIMIT)
    {
        return Err(p.refuse(
            "theta_init",
            format!(
                "value {} is {t}: the actor's θ1..θp2 must be in [-{THETA_LIMIT}, {THETA_LIMIT}]",
                i + 1
            ),
        ));
    }
    c.actor.initial_theta = theta.try_into().map_err(|_| {
        p.refuse(
            "theta_init",
            format!(
                "{} values given, expected {N_THETA} ([θ1..θ6, θp1, θp2, θ9])",
                theta.len()
            ),
        )
    })?;
    c.actor.sigma_feedback = per_term::<6>(p, "sigma_feedback")?;
    c.actor.sigma_posture = per_term::<2>(p, "sigma_posture")?;

    let l = &mut c.learning;
    let (epsilon, alpha, cap) = (p.double("step_epsilon"), p.double("step_alpha"), p.double("step_cap"));
    let rules = [
        ("normalised", StepRule::Normalised { epsilon }),
        ("alpha", StepRule::Alpha { alpha }),
        ("capped", StepRule::Capped { alpha, cap }),
    ];
    // The chosen rule (the preset's for ''), with this node's numbers.
    let rule = std::mem::discriminant(&choice(p, "step_rule", Some(l.step), &rules)?);
    l.step = rules
        .iter()
        .map(|(_, r)| *r)
        .find(|r| std::mem::discriminant(r) == rule)
        .expect("every rule is listed");
    match p.double("step_decay") {
        -1.0 => {}
        k if k < 0.0 => {
            return Err(p.refuse(
                "step_decay",
                format!("expected -1 (the preset's), 0 (constant) or k > 0, got {k}"),
            ));
        }
        k => l.step_decay = Some(k).filter(|k| *k > 0.0),
    }
    l.return_kind = choice(
        p,
        "return_mode",
        None,
        &[("sum", ReturnKind::Sum), ("mean", ReturnKind::Mean)],
    )?;
    l.ar_horizon = choice(
        p,
        "ar_horizon",
        Some(l.ar_horizon),
        &[("planned", ArHorizon::Planned), ("lasted", ArHorizon::Lasted)],
    )?;
    l.slope_change = choice(
        p,
        "slope_change",
        None,
        &[("new_task", SlopeChange::NewTask), ("continue", SlopeChange::Continue)],
    )?;
    l.gamma = p.double("gamma");
    match p.integer("gar_window") {
        -1 => {}
        0 => l.gar_window = None,
        n => l.gar_window = Some(n as u32),
    }
    l.episodes_per_evaluation = p.integer("episodes_per_evaluation") as u32;
    l.min_episodes = p.integer("min_episodes") as u32;
    l.max_consecutive_failures = p.integer("max_consecutive_failures") as u32;
    l.max_episodes = p.integer("max_episodes") as u32;
    l.forgetting = p.double("forgetting");

    l.terminal_basis_scale = p.double("terminal_basis_scale");
    l.ridge_diag = p.double("ridge_diag");
    l.ridge_identity = p.double("ridge_identity");

    let g = &mut c.cpg;
    g.hopf.omega_down_hz = p.double("omega_down_hz");
    g.output_strength = p.double("output_strength");
    g.motorneuron_rate = p.double("motorneuron_rate");
    g.control_period = p.double("control_period");
    g.hopf.fast_half = choice(
        p,
        "fast_half",
        Some(g.hopf.fast_half),
        &[("text", FastHalf::Text), ("printed", FastHalf::Printed)],
    )?;
    g.directions = choice(
        p,
        "output_directions",
        Some(g.directions),
        &[("a1", Directions::AppendixA1), ("a2", Directions::PaperA2)],
    )?;
    let swing_half = KneeChannel::SwingHalf {
        gain: p.double("knee_gain"),
    };
    g.knee = match choice(
        p,
        "knee_channel",
        Some(g.knee),
        &[("swing_half", swing_half), ("paper_sum", KneeChannel::PaperSum)],
    )? {
        KneeChannel::SwingHalf { .. } => swing_half,
        paper => paper,
    };
    g.roll.mode = choice(
        p,
        "roll_mode",
        Some(g.roll.mode),
        &[("sway", RollMode::Sway), ("mirror", RollMode::Mirror)],
    )?;
    match p.double_array("roll_gains") {
        [] => {}
        [h, a] => (g.roll.hip_gain, g.roll.ankle_gain) = (*h, *a),
        v => {
            return Err(p.refuse(
                "roll_gains",
                format!("{} values given, expected [g_h, g_a] or []", v.len()),
            ));
        }
    }
    c.validate().map_err(|e| KitError::Param(e.to_string()))?;
    if c.learning.min_episodes > c.learning.max_episodes {
        // Legal (the eNAC statistics carry over from slope to slope), but on
        // one slope θ never moves.
        tracing::warn!(
            "min_episodes {} is above max_episodes {}: no θ update before a later slope",
            c.learning.min_episodes,
            c.learning.max_episodes
        );
    }

    let seed = p.integer("seed") as u64;
    let run_dir = match p.string("run_dir") {
        "" => toddler_kit::default_run_dir(seed),
        dir => PathBuf::from(dir),
    };
    let limits = match p.string("urdf_file") {
        "" => JointLimits::builtin(),
        path => std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read {path:?}: {e}"))
            .and_then(|text| JointLimits::from_urdf(&text))
            .map_err(|e| p.refuse("urdf_file", e))?,
    };
    Ok(NodeConfig {
        learner: c,
        seed,
        run_dir,
        limits,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use toddler_kit::args::RosArgs;
    fn config(args: &[&str]) -> Result<NodeConfig, KitError> {
        let mut all = vec!["--ros-args"];
        for a in args {
            all.extend(["-p", a]);
        }
        let params = Params::resolve(decls(), "/learner", &RosArgs::parse(all)?)?;
        node_config(&params)
    }

    #[test]
    fn defaults_are_the_stepping_preset() {
        let c = config(&[]).unwrap();
        assert_eq!(c.learner, LearnerConfig::default());
        assert_eq!(c.seed, 1);
        assert_eq!(c.run_dir, PathBuf::from("bags/seed1"));
    }

    #[test]
    fn paper_preset_alone_is_the_paper() {
        let c = config(&["preset:=paper"]).unwrap();
        assert_eq!(c.learner, LearnerConfig::paper());
        assert_eq!(c.learner.cpg.hopf.fast_half, FastHalf::Printed);
        assert_eq!(c.learner.cpg.directions, Directions::PaperA2);
    }

    #[test]
    fn every_parameter_reaches_its_field() {
        let c = config(&[
            "seed:=7",
            "run_dir:=/tmp/r",
            "theta_init:=[1, 2, 3, 4, 5, 6, 7, 8, 9]",
            "step_rule:=capped",
            "step_alpha:=0.2",
            "step_cap:=0.1",
            "step_decay:=50",
            "return_mode:=mean",
            "gamma:=0.99",
            "gar_window:=0",
            "episodes_per_evaluation:=3",
            "min_episodes:=12",
            "max_consecutive_failures:=5",
            "max_episodes:=40",
            "forgetting:=0.9",
            "sigma_feedback:=[0.01]",
            "sigma_posture:=[0.03, 0.04]",
            "omega_down_hz:=1.0",
            "output_strength:=0.25",
            "knee_gain:=0.6",
            "motorneuron_rate:=20",
            "control_period:=0.02",
            "terminal_basis_scale:=0.2",
            "ridge_diag:=0.01",
            "ridge_identity:=1e-6",
            "roll_gains:=[-0.3, 0.2]",
        ])
        .unwrap();
        assert_eq!((c.seed, c.run_dir), (7, PathBuf::from("/tmp/r")));
        let (a, l, p) = (&c.learner.actor, &c.learner.learning, &c.learner.cpg);
        assert_eq!(a.initial_theta, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
        assert_eq!(a.sigma_feedback, [0.01; 6]);
        assert_eq!(a.sigma_posture, [0.03, 0.04]);
        assert_eq!(l.step, StepRule::Capped { alpha: 0.2, cap: 0.1 });
        assert_eq!(l.step_decay, Some(50.0));
        assert_eq!(l.return_kind, ReturnKind::Mean);
        assert_eq!(l.gamma, 0.99);
        assert_eq!(l.gar_window, None);
        assert_eq!((l.episodes_per_evaluation, l.min_episodes), (3, 12));
        assert_eq!((l.max_consecutive_failures, l.max_episodes), (5, 40));
        assert_eq!(l.forgetting, 0.9);
        assert_eq!((p.hopf.omega_down_hz, p.output_strength), (1.0, 0.25));
        assert_eq!(p.knee, KneeChannel::SwingHalf { gain: 0.6 });
        assert_eq!(p.motorneuron_rate, 20.0);
        assert_eq!(p.control_period, 0.02);
        assert_eq!((p.roll.hip_gain, p.roll.ankle_gain), (-0.3, 0.2));
        assert_eq!(
            (l.terminal_basis_scale, l.ridge_diag, l.ridge_identity),
            (0.2, 0.01, 1e-6)
        );

        let c = config(&[
            "preset:=paper",
            "step_rule:=normalised",
            "step_epsilon:=0.3",
            "gar_window:=7",
        ])
        .unwrap();
        assert_eq!(c.learner.learning.step, StepRule::Normalised { epsilon: 0.3 });
        assert_eq!(c.learner.learning.gar_window, Some(7));
        assert_eq!(
            c.learner.cpg.knee,
            KneeChannel::PaperSum,
            "knee_gain does not touch the paper's knee"
        );
        let c = config(&["preset:=paper", "step_alpha:=0.02"]).unwrap();
        assert_eq!(c.learner.learning.step, StepRule::Alpha { alpha: 0.02 });
    }

    /// Each of the paper's forms can be chosen alone on the stepping preset
    /// (README, "Where we depart from the paper"), and all of them together
    /// are the paper preset.
    #[test]
    fn each_paper_form_is_selectable_alone_and_together_they_are_the_paper() {
        let stepping = LearnerConfig::default();
        let paper = LearnerConfig::paper();
        type Field = fn(&LearnerConfig) -> String;
        let forms: [(&str, Field); 6] = [
            ("fast_half:=printed", |c| format!("{:?}", c.cpg.hopf.fast_half)),
            ("output_directions:=a2", |c| format!("{:?}", c.cpg.directions)),
            ("knee_channel:=paper_sum", |c| format!("{:?}", c.cpg.knee)),
            ("roll_mode:=mirror", |c| format!("{:?}", c.cpg.roll.mode)),
            ("roll_gains:=[0.25, 0.25]", |c| {
                format!("{:?}", (c.cpg.roll.hip_gain, c.cpg.roll.ankle_gain))
            }),
            ("ar_horizon:=lasted", |c| format!("{:?}", c.learning.ar_horizon)),
        ];
        for (arg, field) in forms {
            let c = config(&[arg]).unwrap().learner;
            assert_eq!(field(&c), field(&paper), "{arg}");
            assert_ne!(field(&c), field(&stepping), "{arg} changes something");
            // Nothing else moved.
            let mut back = c.clone();
            back.cpg.hopf.fast_half = stepping.cpg.hopf.fast_half;
            back.cpg.directions = stepping.cpg.directions;
            back.cpg.knee = stepping.cpg.knee;
            back.cpg.roll = stepping.cpg.roll.clone();
            back.learning.ar_horizon = stepping.learning.ar_horizon;
            assert_eq!(back, stepping, "{arg} changed another field");
        }
        // The step of the README's row 7: constant α·w, GAR over all history.
        let c = config(&["step_rule:=alpha", "gar_window:=0", "step_decay:=0"])
            .unwrap()
            .learner;
        assert_eq!(c.learning.step, paper.learning.step);
        assert_eq!((c.learning.gar_window, c.learning.step_decay), (None, None));
        let all = config(&[
            "fast_half:=printed",
            "output_directions:=a2",
            "knee_channel:=paper_sum",
            "roll_mode:=mirror",
            "roll_gains:=[0.25, 0.25]",
            "ar_horizon:=lasted",
            "step_rule:=alpha",
            "gar_window:=0",
            "step_decay:=0",
        ])
        .unwrap();
        assert_eq!(all.learner, paper);
        // And the other way round on the paper preset.
        let c = config(&["preset:=paper", "knee_channel:=swing_half", "fast_half:=text"])
            .unwrap()
            .learner;
        assert_eq!((c.cpg.knee, c.cpg.hopf.fast_half), (stepping.cpg.knee, FastHalf::Text));
    }

    #[test]
    fn a_learned_runs_theta_with_its_large_critic_weight_is_a_valid_start() {
        let c = config(&["theta_init:=[0.1, 0, 0, 0, 3, 3, 0.05, -0.03, 78678.96]"]).unwrap();
        assert_eq!(c.learner.actor.initial_theta[8], 78678.96);
    }

    #[test]
    fn bad_values_are_one_line_errors_naming_the_parameter() {
        for (arg, name) in [
            ("preset:=walking", "'preset'"),
            ("theta_init:=[1, 2]", "'theta_init'"),
            ("theta_init:=[0, 0, 0, 0, 300, 3, 0, 0, 0]", "'theta_init'"),
            ("theta_init:=[0, 0, 0, 0, 3, 3, 0, 0, 2e12]", "'theta_init'"),
            ("step_rule:=fast", "'step_rule'"),
            ("return_mode:=median", "'return_mode'"),
            ("sigma_feedback:=[0.1, 0.2]", "'sigma_feedback'"),
            ("min_episodes:=0", "'min_episodes'"),
            ("gar_window:=-2", "'gar_window'"),
            ("seed:=-1", "'seed'"),
            ("sede:=1", "'sede'"),
            ("fast_half:=slow", "'fast_half'"),
            ("output_directions:=a3", "'output_directions'"),
            ("knee_channel:=none", "'knee_channel'"),
            ("roll_mode:=spin", "'roll_mode'"),
            ("roll_gains:=[0.1]", "'roll_gains'"),
            ("slope_change:=later", "'slope_change'"),
            ("preset:=fast", "'preset'"),
            ("step_decay:=-0.5", "'step_decay'"),
        ] {
            let e = config(&[arg]).unwrap_err();
            let msg = e.to_string();
            assert!(matches!(e, KitError::Param(_)), "{arg}: {msg}");
            assert!(msg.contains(name) && !msg.contains('\n'), "{arg}: {msg}");
        }
    }
}
