//! The Rust side of the Cyclone DDS interop harness (`tests/interop/`).
//!
//! Values are *canonical*: both sides derive them from the same `.msg` files
//! with the same walk (see [`canonical_cdr`] and `tests/interop/rosidl.py`),
//! so neither side hard-codes a value and a field-order mistake on either side
//! shows up as a mismatch. The node
//! - publishes the canonical sample of every standard and project message on
//!   `interop/<pkg>_<Type>` every 100 ms (Cyclone checks each field), all of
//!   them in one `coalesce_writes`, so Cyclone reads datagrams that carry the
//!   DATA of several writers (the patched RustDDS, `third_party/README.md`);
//! - subscribes to `interop/py_cmd` (JointState), compares what Cyclone sent
//!   with the canonical JointState and reports on `interop/py_verdict`;
//! - serves `~/reset` (toddler_msgs/srv/Reset, Cyclone service mapping): a
//!   canonical request gets the canonical response, anything else
//!   `success=false`;
//! - is listed in `ros_discovery_info` by ros2-client.

use std::process::ExitCode;
use std::time::Duration;

use ros2_client::Server;
use toddler_kit::{Kit, KitError, qos, run};
use toddler_msgs::cdr::{CDR_LE_HEADER, from_cdr};
use toddler_msgs::definition;
use toddler_msgs::ros::*;
use toddler_msgs::*;

/// Little-endian XCDR1 body writer with alignment relative to the body start.
struct Cdr(Vec<u8>);

impl Cdr {
    fn align(&mut self, n: usize) {
        while !(self.0.len() - 4).is_multiple_of(n) {
            self.0.push(0);
        }
    }
    fn prim(&mut self, bytes: &[u8]) {
        self.align(bytes.len());
        self.0.extend_from_slice(bytes);
    }
}

/// One leaf value of the canonical walk, from the running counter `n`.
fn leaf(ty: &str, n: &mut u64, out: &mut Cdr) {
    if ty.contains('/') {
        return walk(ty, n, out);
    }
    *n += 1;
    let k = *n;
    let small = k % 100;
    match ty {
        "float64" => out.prim(&(k as f64 + 0.5).to_le_bytes()),
        "float32" => out.prim(&(k as f32 + 0.5).to_le_bytes()),
        "bool" => out.prim(&[(k % 2) as u8]),
        "int8" | "uint8" | "byte" | "char" => out.prim(&[small as u8]),
        "int16" | "uint16" => out.prim(&(small as u16).to_le_bytes()),
        "int32" | "uint32" => out.prim(&(small as u32).to_le_bytes()),
        "int64" | "uint64" => out.prim(&small.to_le_bytes()),
        "string" => {
            let s = format!("s{k}");
            out.prim(&(s.len() as u32 + 1).to_le_bytes());
            out.0.extend_from_slice(s.as_bytes());
            out.0.push(0);
        }
        other => panic!("unknown primitive type {other}"),
    }
}

/// Walks a message definition field by field: a fixed array `T[N]` has N
/// elements, a sequence `T[]` / `T[<=N]` has 2.
fn walk(type_name: &str, n: &mut u64, out: &mut Cdr) {
    let (fields, _) = definition::parse(type_name).unwrap_or_else(|e| panic!("{type_name}: {e}"));
    for f in fields {
        match f.ty.split_once('[') {
            None => leaf(&f.ty, n, out),
            Some((base, rest)) => {
                let inner = rest.trim_end_matches(']');
                let len = if inner.is_empty() || inner.starts_with("<=") {
                    out.prim(&2u32.to_le_bytes());
                    2
                } else {
                    inner.parse().expect("array length")
                };
                for _ in 0..len {
                    leaf(base, n, out);
                }
            }
        }
    }
}

/// The canonical CDR payload of `type_name` (`pkg/msg/Type`).
fn canonical_cdr(type_name: &str) -> Vec<u8> {
    let mut out = Cdr(CDR_LE_HEADER.to_vec());
    walk(type_name, &mut 0, &mut out);
    out.0
}

fn canonical<M: RosMessage>() -> M {
    from_cdr(&canonical_cdr(M::TYPE_NAME)).unwrap_or_else(|e| panic!("canonical {}: {e}", M::TYPE_NAME))
}

type PublishFn = Box<dyn Fn() -> Result<(), KitError>>;

fn publish_canonical<M: RosMessage + ros2_client::Message + Clone + 'static>(
    kit: &mut Kit,
) -> Result<PublishFn, KitError> {
    let (pkg, name) = M::package_and_name();
    let publisher = kit.publisher::<M>(&format!("interop/{pkg}_{name}"), qos::sensor())?;
    let value: M = canonical();
    Ok(Box::new(move || {
        publisher
            .publish(value.clone())
            .map_err(|e| KitError::Dds(e.to_string()))
    }))
}

fn main() -> ExitCode {
    run(|| {
        let mut kit = Kit::from_env("interop_node", vec![])?;
        macro_rules! all { ($($t:ty),* $(,)?) => { vec![$(publish_canonical::<$t>(&mut kit)?),*] } }
        let publishers = toddler_msgs::with_topic_types!(all);
        let py_cmd = kit.subscription::<JointState>("interop/py_cmd", qos::command())?;
        let verdict = kit.publisher::<StringMsg>("interop/py_verdict", qos::command())?;
        let reset: Server<ResetRequest, ResetResponse> = kit.server("~/reset", "toddler_msgs/srv/Reset")?;
        let (want_cmd, want_req, answer) = (
            canonical::<JointState>(),
            canonical::<ResetRequest>(),
            canonical::<ResetResponse>(),
        );
        println!("interop_node ready");
        let mut last_verdict: Option<String> = None;
        while !kit.shutdown().requested() {
            toddler_kit::coalesce_writes(|| publishers.iter().try_for_each(|p| p()))?;
            while let Ok(Some((cmd, _))) = py_cmd.take() {
                last_verdict = Some(if cmd == want_cmd {
                    "py_cmd ok".into()
                } else {
                    format!("py_cmd MISMATCH: {cmd:?}")
                });
            }
            if let Some(v) = &last_verdict {
                verdict
                    .publish(StringMsg { data: v.clone() })
                    .map_err(|e| KitError::Dds(e.to_string()))?;
            }
            while let Ok(Some((id, req))) = reset.receive_request() {
                let resp = if req == want_req {
                    answer.clone()
                } else {
                    ResetResponse {
                        success: false,
                        message: format!("unexpected request {req:?}"),
                        ..answer.clone()
                    }
                };
                reset
                    .send_response(id, resp)
                    .map_err(|e| KitError::Dds(e.to_string()))?;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        Ok(())
    })
}
