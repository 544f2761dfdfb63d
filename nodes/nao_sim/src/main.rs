//! The `nao_sim` node: the simulated NAO on ROS 2 topics, stepping in
//! lockstep with the learner and the stability indicator (docs/protocol.md).

use std::process::ExitCode;
use std::time::{Duration, Instant};

use ros2_client::Publisher;
use toddler_kit::args::RosArgs;
use toddler_kit::context::ContextConfig;
use toddler_kit::shutdown::Shutdown;
use toddler_kit::waiter::{Waiter, take};
use toddler_kit::{Kit, KitError, qos};
use toddler_msgs::{ResetRequest, ResetResponse, SimStatus};
use toddler_nao_sim::stepper::Progress;
use toddler_nao_sim::{StepMessages, params};

struct Outputs {
    clock: Publisher<toddler_msgs::ros::Clock>,
    joint_states: Publisher<toddler_msgs::ros::JointState>,
    imu: Publisher<toddler_msgs::ros::Imu>,
    foot_pressure: Publisher<toddler_msgs::FootPressure>,
    ground_truth: Publisher<toddler_msgs::GroundTruth>,
    tf: Publisher<toddler_msgs::ros::TFMessage>,
    status: Publisher<SimStatus>,
}

impl Outputs {
    /// One step's samples leave together, one datagram per reader process
    /// (`coalesce_writes`); in write order: what the learner and the indicator
    /// wait for first, `tf` and `clock`, which only the recorder and viewers
    /// need, last.
    fn send(&self, m: &StepMessages) -> Result<(), KitError> {
        toddler_kit::coalesce_writes(|| self.send_each(m))
    }

    fn send_each(&self, m: &StepMessages) -> Result<(), KitError> {
        let e = |what: &str, err: &dyn std::fmt::Display| KitError::Dds(format!("publish {what}: {err}"));
        self.joint_states
            .publish(m.joint_states.clone())
            .map_err(|x| e("joint_states", &x))?;
        self.foot_pressure
            .publish(m.foot_pressure.clone())
            .map_err(|x| e("foot_pressure", &x))?;
        self.imu.publish(m.imu.clone()).map_err(|x| e("imu", &x))?;
        self.ground_truth
            .publish(m.ground_truth.clone())
            .map_err(|x| e("ground_truth", &x))?;
        self.tf.publish(m.tf.clone()).map_err(|x| e("tf", &x))?;
        self.clock.publish(m.clock.clone()).map_err(|x| e("clock", &x))
    }
}

fn main() -> ExitCode {
    toddler_kit::run(|| {
        // nao_sim is the clock source: it never subscribes to /clock itself.
        // A RustDDS reader in the writer's own participant never acknowledges,
        // so with use_sim_time the reliable /clock writer held every sample
        // unacknowledged and blocked for good once its 8192-sample window was
        // full (every run stalled in its third 30 s episode, at step ~2185).
        let mut args = RosArgs::from_env()?;
        args.force(
            "use_sim_time",
            false.into(),
            "nao_sim is the clock source (it publishes /clock) and keeps wall time",
        );
        let setup = Kit::setup("nao_sim", params::decls(), args, ContextConfig::from_env()?)?;
        let mut stepper = params::stepper(setup.params())?;
        if setup.check_only() {
            return Ok(());
        }
        let mut kit = setup.start(Shutdown::install()?)?;

        let out = Outputs {
            clock: kit.publisher("/clock", qos::clock())?,
            joint_states: kit.publisher("joint_states", qos::sensor())?,
            imu: kit.publisher("imu", qos::sensor())?,
            foot_pressure: kit.publisher("foot_pressure", qos::sensor())?,
            ground_truth: kit.publisher("ground_truth", qos::sensor())?,
            tf: kit.publisher("tf", qos::sensor())?,
            status: kit.publisher("sim_status", qos::sensor())?,
        };
        let description = kit.publisher("robot_description", qos::latched())?;
        let tf_static = kit.publisher("tf_static", qos::latched())?;
        let dds = |e: &dyn std::fmt::Display| KitError::Dds(e.to_string());
        description.publish(stepper.robot_description()).map_err(|e| dds(&e))?;
        let mut statics = stepper.tf_static();
        tf_static.publish(statics.clone()).map_err(|e| dds(&e))?;

        let mut commands = kit.subscription("joint_commands", qos::lockstep_input())?;
        let mut rewards = kit.subscription("reward", qos::lockstep_input())?;
        let mut reset = kit.server::<ResetRequest, ResetResponse>("~/reset", "toddler_msgs/srv/Reset")?;
        let mut waiter = Waiter::new()?;
        waiter.register(&mut commands)?;
        waiter.register(&mut rewards)?;
        waiter.register(&mut reset)?;
        tracing::info!(
            "nao_sim ready, control period {} s; waiting for ~/reset",
            kit.params().double("control_period")
        );

        let send = |m: &StepMessages| out.send(m);
        while !kit.shutdown().requested() {
            while let Some((id, req)) = reset.receive_request().map_err(|e| dds(&e))? {
                let (resp, fresh) = stepper.reset(&req);
                if !resp.success {
                    tracing::warn!("{}", resp.message);
                }
                // Another slope moves the ground frame: published before the
                // answer, so the supervisor's bag of this episode opens with it.
                if fresh {
                    let now = stepper.tf_static();
                    if now != statics {
                        statics = now;
                        tf_static.publish(statics.clone()).map_err(|e| dds(&e))?;
                    }
                }
                reset
                    .send_response(id, resp)
                    .map_err(|e| KitError::Dds(format!("reset response: {e:?}")))?;
                if fresh {
                    tracing::info!(
                        "episode {} (attempt {}): slope {} rad, {} steps",
                        req.episode,
                        req.attempt,
                        req.slope,
                        req.max_steps
                    );
                    stepper.start(Instant::now(), send)?;
                }
            }
            let mut statuses = Vec::new();
            let mut note = |p: Progress| match p {
                Progress::Ended(status) | Progress::Stepped(Some(status)) => statuses.push(status),
                Progress::Stepped(None) | Progress::Waiting => {}
            };
            while let Some(cmd) = take(&commands, "joint_commands")? {
                note(stepper.on_command(cmd, Instant::now(), send)?);
            }
            while let Some(r) = take(&rewards, "reward")? {
                note(stepper.on_reward(r, Instant::now(), send)?);
            }
            for status in statuses {
                out.status.publish(status).map_err(|e| dds(&e))?;
            }
            let now = Instant::now();
            stepper.poll(now, send)?;
            let wait = stepper
                .deadline()
                .map_or(Duration::from_millis(100), |d| d.saturating_duration_since(now));
            kit.serve_parameters()?;
            waiter.wait(wait)?;
        }
        tracing::info!(
            "stopping: {} re-sends, {} late answers ignored; {}",
            stepper.resends(),
            stepper.stale_answers(),
            stepper.step_wall()
        );
        Ok(())
    })
}
