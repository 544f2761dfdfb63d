//! [`Kit`]: one toddler node = command line + parameters + logging + one DDS
//! participant + clock + shutdown flag, created in that order so that every
//! user error is reported before any network traffic.

use std::time::Duration;

use ros2_client::{
    Client, Context, MessageTypeName, Node, NodeName, NodeOptions, Publisher, QosProfile, Server, ServiceTypeName,
    Subscription,
};
use serde::Serialize;
use toddler_msgs::RosMessage;
use toddler_msgs::ros::{Clock, Time};

use crate::args::RosArgs;
use crate::clock::NodeClock;
use crate::context::ContextConfig;
use crate::names::NameResolver;
use crate::param_services::{self, ParamServices};
use crate::params::{ParamDecl, Params};
use crate::sched::{self, SCHED_SLICE};
use crate::service::SERVICE_MAPPING;
use crate::shutdown::Shutdown;
use crate::{KitError, logging, qos};

/// A running toddler node. Dropping it drops the participant, so peers see
/// the node leave.
pub struct Kit {
    // Field order is drop order: the node's servers and readers, then the
    // node, before the context that owns the participant.
    param_services: ParamServices,
    clock: NodeClock,
    node: Node,
    context: Context,
    names: NameResolver,
    params: Params,
    shutdown: Shutdown,
    user_args: Vec<String>,
    params_files: Vec<std::path::PathBuf>,
    /// When the parameter services were last polled (see `serve_parameters`).
    param_poll: std::cell::Cell<std::time::Instant>,
}

/// The node argument (before `--ros-args`) that makes a node check its
/// command line, parameters and configuration and exit, 0 when all are
/// valid, before it joins the ROS graph ([`Setup::check_only`]). A launcher
/// runs each node so before starting any of them.
pub const CHECK_PARAMS: &str = "--check-params";

/// The parameter that runs a node's RustDDS event loop on its main thread,
/// inside [`Waiter::wait`](crate::waiter::Waiter::wait), instead of on a
/// thread of its own (RustDDS patch 6, `third_party/README.md`). A node whose
/// main thread waits for its samples (the lockstep's) saves a thread
/// hand-off per sample each way; one that works long between waits (the
/// recorder) would hold its peers' samples and acknowledgements back
/// meanwhile. Only a node whose every wait is a `Waiter::wait` may declare
/// it (nao_sim, the learner, the indicator; `lockstep_peer` for its
/// round-trip modes): a node that does not has its event loop on a thread.
pub const INLINE_EVENT_LOOP: &str = "dds_inline_event_loop";

/// The declaration of [`INLINE_EVENT_LOOP`] with a node's default.
pub fn inline_event_loop_decl(default: bool) -> ParamDecl {
    ParamDecl::bool(
        INLINE_EVENT_LOOP,
        default,
        "Run the DDS event loop on the node's main thread while it waits (true), or on a thread of its own",
    )
}

fn declared(params: &Params, name: &str) -> bool {
    params.decls().iter().any(|d| d.name == name)
}

/// A node before it joins the ROS graph: command line, names and parameters
/// resolved and checked, logging set up, no DDS participant yet. A node maps
/// its parameters to its configuration here, so that a bad value or
/// combination stops it before any network traffic.
pub struct Setup {
    args: RosArgs,
    config: ContextConfig,
    names: NameResolver,
    params: Params,
    logger: String,
    ros_node_name: NodeName,
    clock_budget: Duration,
}

impl Setup {
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// True when the node was started with [`CHECK_PARAMS`]: everything a
    /// start checks before its participant has been checked, and the node
    /// is to exit now, successfully.
    pub fn check_only(&self) -> bool {
        self.args.user_args.iter().any(|a| a == CHECK_PARAMS)
    }

    /// How late the `/clock` samples of a `use_sim_time` node may come (a
    /// DDS latency budget; none by default): a node outside the lockstep
    /// that takes its time only now and then lets nao_sim send them a few
    /// at a time (RustDDS patch 9) instead of one datagram every step.
    pub fn clock_latency_budget(mut self, budget: Duration) -> Self {
        self.clock_budget = budget;
        self
    }

    /// Joins the ROS graph: the participant, clock, parameter services.
    pub fn start(self, shutdown: Shutdown) -> Result<Kit, KitError> {
        let Setup {
            args,
            config,
            names,
            params,
            logger,
            ros_node_name,
            clock_budget,
        } = self;
        // Only a node that declares the parameter waits through `Waiter`
        // alone, which is what runs an inline loop.
        let inline = declared(&params, INLINE_EVENT_LOOP) && params.bool(INLINE_EVENT_LOOP);
        // Before the participant starts its threads, so they inherit it. Not
        // fatal: the node runs as well, only answers later beside a busy one.
        let slice = declared(&params, SCHED_SLICE).then(|| params.integer(SCHED_SLICE));
        if let Some(us) = slice.filter(|&us| us != 0)
            && let Err(e) = sched::request_slice(us)
        {
            tracing::warn!("{e}; the node keeps the kernel's slice");
        }
        let context = config.create_context(inline)?;
        // No Spinner is ever created (see clock.rs), so ros2-client's own
        // parameter services would never run; say so explicitly.
        // The /rosout writer is the kit's own, with rcl's QoS (qos::rosout):
        // ros2-client's keeps only the last record.
        let options = NodeOptions::new().enable_rosout(false).start_parameter_services(false);
        let mut node = context
            .new_node(ros_node_name, options)
            .map_err(|e| KitError::Dds(format!("cannot create node {}: {e}", names.fully_qualified_node_name())))?;

        let clock = if params.bool("use_sim_time") {
            let topic = node
                .create_topic(&names.ros_name("/clock")?, message_type::<Clock>(), &qos::clock())
                .map_err(dds_err("/clock"))?;
            let qos = qos::clock_subscription().latency_budget(clock_budget);
            let sub = node.create_subscription(&topic, Some(qos));
            NodeClock::sim(sub.map_err(dds_err("/clock"))?)
        } else {
            NodeClock::Wall
        };
        if !args.disable_rosout_logs {
            let rosout = node
                .create_publisher(&context.get_rosout_topic(), Some(qos::rosout()))
                .map_err(dds_err("/rosout"))?;
            logging::attach(rosout, &logger);
        }
        for line in params.ignored() {
            tracing::warn!("{line}");
        }
        tracing::info!(
            "node {} up on ROS_DOMAIN_ID={} ({:?}), use_sim_time={}",
            names.fully_qualified_node_name(),
            config.domain_id,
            config.range,
            clock.is_sim()
        );
        let param_services = ParamServices::new(&mut node, &names)?;
        param_services::announce(&node, &params, clock.now(), &names.fully_qualified_node_name());
        Ok(Kit {
            clock,
            node,
            context,
            names,
            params,
            shutdown,
            params_files: args.params_files(),
            user_args: args.user_args,
            param_services,
            param_poll: std::cell::Cell::new(std::time::Instant::now()),
        })
    }
}

impl Kit {
    /// The usual start: command line from `std::env::args()`, domain and
    /// discovery range from the environment, SIGINT/SIGTERM/SIGHUP handlers.
    /// `use_sim_time` is declared for every node.
    pub fn from_env(default_name: &str, decls: Vec<ParamDecl>) -> Result<Kit, KitError> {
        Kit::setup_from_env(default_name, decls)?.start(Shutdown::install()?)
    }

    /// The first half of [`Kit::from_env`]: everything up to the participant.
    pub fn setup_from_env(default_name: &str, decls: Vec<ParamDecl>) -> Result<Setup, KitError> {
        Kit::setup(default_name, decls, RosArgs::from_env()?, ContextConfig::from_env()?)
    }

    /// The same with every input explicit (tests, in-process setups).
    pub fn new(
        default_name: &str,
        decls: Vec<ParamDecl>,
        args: RosArgs,
        config: ContextConfig,
        shutdown: Shutdown,
    ) -> Result<Kit, KitError> {
        Kit::setup(default_name, decls, args, config)?.start(shutdown)
    }

    /// Resolves the command line's names and parameters against `decls`.
    pub fn setup(
        default_name: &str,
        mut decls: Vec<ParamDecl>,
        args: RosArgs,
        config: ContextConfig,
    ) -> Result<Setup, KitError> {
        let node_name = args.node_name(default_name).unwrap_or(default_name).to_owned();
        let names = NameResolver::new(
            args.namespace(default_name).unwrap_or("/"),
            &node_name,
            &args.remaps_for(&node_name),
        )?;
        if !decls.iter().any(|d| d.name == "use_sim_time") {
            decls.push(ParamDecl::bool(
                "use_sim_time",
                false,
                "Take time from /clock (rosgraph_msgs/msg/Clock)",
            ));
        }
        let params = Params::resolve(decls, &names.fully_qualified_node_name(), &args)?;
        if declared(&params, SCHED_SLICE) {
            sched::check(params.integer(SCHED_SLICE)).map_err(|why| params.refuse(SCHED_SLICE, why))?;
        }
        let logger = names
            .fully_qualified_node_name()
            .trim_start_matches('/')
            .replace('/', ".");
        logging::init(&args.log_levels, &logger, !args.disable_stdout_logs);

        // Checked before the participant exists, so a bad name is the only
        // line the node prints.
        let ros_node_name = NodeName::new(names.namespace(), names.node())
            .map_err(|e| KitError::Name(format!("invalid node name {:?}: {e:?}", names.node())))?;
        Ok(Setup {
            args,
            config,
            names,
            params,
            logger,
            ros_node_name,
            clock_budget: Duration::ZERO,
        })
    }

    /// Answers `ros2 param list/get/describe` requests. Cheap to call from a
    /// hot loop: it polls the services at most every 50 ms.
    pub fn serve_parameters(&self) -> Result<(), KitError> {
        let now = std::time::Instant::now();
        if now.duration_since(self.param_poll.get()) < std::time::Duration::from_millis(50) {
            return Ok(());
        }
        self.param_poll.set(now);
        self.param_services.serve(&self.params).map(|_| ())
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The `--params-file`s of the command line, in its order.
    pub fn params_files(&self) -> &[std::path::PathBuf] {
        &self.params_files
    }

    /// Command-line arguments that were not ROS arguments.
    pub fn user_args(&self) -> &[String] {
        &self.user_args
    }

    pub fn names(&self) -> &NameResolver {
        &self.names
    }

    pub fn shutdown(&self) -> &Shutdown {
        &self.shutdown
    }

    /// Node time (sim time when `use_sim_time` is true).
    pub fn now(&self) -> Time {
        self.clock.now()
    }

    pub fn domain_id(&self) -> u16 {
        self.context.domain_id()
    }

    /// A publisher on `name` (relative names are resolved and remapped).
    pub fn publisher<M: RosMessage + Serialize>(
        &mut self,
        name: &str,
        qos: QosProfile,
    ) -> Result<Publisher<M>, KitError> {
        let topic = self
            .node
            .create_topic(&self.names.ros_name(name)?, message_type::<M>(), &qos)
            .map_err(dds_err(name))?;
        self.node.create_publisher(&topic, None).map_err(dds_err(name))
    }

    /// A subscription on `name` (relative names are resolved and remapped).
    pub fn subscription<M: RosMessage + 'static>(
        &mut self,
        name: &str,
        qos: QosProfile,
    ) -> Result<Subscription<M>, KitError> {
        let topic = self
            .node
            .create_topic(&self.names.ros_name(name)?, message_type::<M>(), &qos)
            .map_err(dds_err(name))?;
        self.node.create_subscription(&topic, None).map_err(dds_err(name))
    }

    /// A service server for `srv_type` (`pkg/srv/Type`), with the project's
    /// [`SERVICE_MAPPING`].
    pub fn server<Req, Resp>(&mut self, name: &str, srv_type: &str) -> Result<Server<Req, Resp>, KitError>
    where
        Req: ros2_client::Message + Clone + 'static,
        Resp: ros2_client::Message + 'static,
    {
        let (name_ros, ty) = (self.names.ros_service_name(name)?, service_type(srv_type)?);
        self.node
            .create_server(SERVICE_MAPPING, &name_ros, &ty, qos::service(), qos::service())
            .map_err(dds_err(name))
    }

    /// A service client for `srv_type` (`pkg/srv/Type`).
    pub fn client<Req, Resp>(&mut self, name: &str, srv_type: &str) -> Result<Client<Req, Resp>, KitError>
    where
        Req: ros2_client::Message + Clone + 'static,
        Resp: ros2_client::Message + 'static,
    {
        let (name_ros, ty) = (self.names.ros_service_name(name)?, service_type(srv_type)?);
        self.node
            .create_client(SERVICE_MAPPING, &name_ros, &ty, qos::service(), qos::service())
            .map_err(dds_err(name))
    }

    /// The ros2-client context (its DDS participant), for readers the kit
    /// does not wrap, such as the recorder's raw-byte readers.
    pub fn context(&self) -> &Context {
        &self.context
    }

    /// The ros2-client node, for what the kit does not wrap.
    pub fn node_mut(&mut self) -> &mut Node {
        &mut self.node
    }
}

impl Drop for Kit {
    fn drop(&mut self) {
        logging::detach();
        // Each node's last line: a launch log shows it stopped, not died.
        tracing::info!("node {} shutting down", self.names.fully_qualified_node_name());
    }
}

fn message_type<M: RosMessage>() -> MessageTypeName {
    let (pkg, name) = M::package_and_name();
    MessageTypeName::new(pkg, name)
}

fn service_type(srv_type: &str) -> Result<ServiceTypeName, KitError> {
    match srv_type.split('/').collect::<Vec<_>>()[..] {
        [pkg, "srv", name] => Ok(ServiceTypeName::new(pkg, name)),
        _ => Err(KitError::Name(format!("service type {srv_type:?} is not pkg/srv/Type"))),
    }
}

fn dds_err<E: std::fmt::Display>(name: &str) -> impl FnOnce(E) -> KitError + '_ {
    move |e| KitError::Dds(format!("{name}: {e}"))
}
