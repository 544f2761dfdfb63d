//! Which ROS 2 service wire mapping toddler speaks, and why.
//!
//! ros2-client offers three incompatible request/reply framings
//! (`ServiceMapping`): `Enhanced` (RPC-over-DDS enhanced; the request id
//! travels as the inline-QoS `related_sample_identity`, as rmw_fastrtps and
//! rmw_connextdds use it), `Basic`, and `Cyclone`.
//!
//! **We use `Cyclone`**: every request and reply payload starts with a 16-byte
//! header `{ u64 client_guid; i64 sequence_number }` followed by the CDR body,
//! exactly as rmw_cyclonedds frames it. Reasons:
//! - a plain Cyclone DDS peer (our interop harness, PyPI `cyclonedds`) can
//!   build and parse that header as two ordinary struct fields; it cannot set
//!   the inline-QoS parameter the Enhanced mapping relies on;
//! - rmw_cyclonedds (ROS 2 with `RMW_IMPLEMENTATION=rmw_cyclonedds_cpp`) then
//!   calls our services, e.g. `ros2 service call /sim/reset ...`.
//!
//! Consequence: a ROS 2 client on the Fast DDS default RMW does not get
//! answers from toddler services; set `RMW_IMPLEMENTATION=rmw_cyclonedds_cpp`.
//! Topics are unaffected (they need no mapping).

use ros2_client::ServiceMapping;

/// The mapping every toddler service server and client uses.
pub const SERVICE_MAPPING: ServiceMapping = ServiceMapping::Cyclone;
