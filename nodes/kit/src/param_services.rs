//! The rcl_interfaces parameter services (`~/list_parameters`,
//! `~/get_parameters`, `~/get_parameter_types`, `~/describe_parameters`,
//! `~/set_parameters`, `~/set_parameters_atomically`), so `ros2 param list`,
//! `get` and `describe` work on our nodes. ros2-client serves them only from
//! its Spinner, which the kit never runs (it would advertise `/clock` with
//! the wrong type), so the kit serves them from the validated [`Params`].
//! Parameters are fixed at start: a set request is refused with a reason.

use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest, GetParameterTypesResponse,
    GetParametersRequest, GetParametersResponse, ListParametersRequest, ListParametersResponse, ListParametersResult,
    SetParametersAtomicallyResponse, SetParametersRequest, SetParametersResponse,
};
use ros2_client::{Node, Server};

use crate::KitError;
use crate::names::NameResolver;
use crate::params::{ParamDecl, ParamValue, Params, Range};
use crate::qos;
use crate::service::SERVICE_MAPPING;

pub struct ParamServices {
    list: Server<ListParametersRequest, ListParametersResponse>,
    get: Server<GetParametersRequest, GetParametersResponse>,
    types: Server<GetParameterTypesRequest, GetParameterTypesResponse>,
    describe: Server<DescribeParametersRequest, DescribeParametersResponse>,
    set: Server<SetParametersRequest, SetParametersResponse>,
    /// SetParametersAtomically's request has SetParameters' fields.
    set_atomic: Server<SetParametersRequest, SetParametersAtomicallyResponse>,
}

const READ_ONLY: &str = "toddler parameters are fixed at start: restart the node with -p name:=value";

impl ParamServices {
    pub fn new(node: &mut Node, names: &NameResolver) -> Result<Self, KitError> {
        fn server<Q, P>(node: &mut Node, names: &NameResolver, srv: &str, ty: &str) -> Result<Server<Q, P>, KitError>
        where
            Q: ros2_client::Message + Clone + 'static,
            P: ros2_client::Message + 'static,
        {
            node.create_server(
                SERVICE_MAPPING,
                &names.ros_service_name(&format!("~/{srv}"))?,
                &ros2_client::ServiceTypeName::new("rcl_interfaces", ty),
                qos::service(),
                qos::service(),
            )
            .map_err(|e| KitError::Dds(format!("parameter service {srv}: {e}")))
        }
        Ok(ParamServices {
            list: server(node, names, "list_parameters", "ListParameters")?,
            get: server(node, names, "get_parameters", "GetParameters")?,
            types: server(node, names, "get_parameter_types", "GetParameterTypes")?,
            describe: server(node, names, "describe_parameters", "DescribeParameters")?,
            set: server(node, names, "set_parameters", "SetParameters")?,
            set_atomic: server(node, names, "set_parameters_atomically", "SetParametersAtomically")?,
        })
    }

    /// Answers every waiting request; returns how many.
    pub fn serve(&self, params: &Params) -> Result<usize, KitError> {
        let dds = |e: &dyn std::fmt::Debug| KitError::Dds(format!("parameter service: {e:?}"));
        let mut n = 0;
        while let Some((id, req)) = self.list.receive_request().map_err(|e| dds(&e))? {
            let names = params
                .decls()
                .iter()
                .map(|d| d.name.clone())
                // rclcpp: a prefix names a parameter or a `prefix.`-namespace of them.
                .filter(|name| {
                    req.prefixes.is_empty()
                        || req
                            .prefixes
                            .iter()
                            .any(|p| name == p || name.strip_prefix(p.as_str()).is_some_and(|r| r.starts_with('.')))
                })
                .collect();
            let result = ListParametersResult {
                names,
                prefixes: vec![],
            };
            self.list
                .send_response(id, ListParametersResponse { result })
                .map_err(|e| dds(&e))?;
            n += 1;
        }
        while let Some((id, req)) = self.get.receive_request().map_err(|e| dds(&e))? {
            let values = each_declared(params, &req.names, |d| value(params, d));
            self.get
                .send_response(id, GetParametersResponse { values })
                .map_err(|e| dds(&e))?;
            n += 1;
        }
        while let Some((id, req)) = self.types.receive_request().map_err(|e| dds(&e))? {
            let values = each_declared(params, &req.names, |d| value(params, d).ptype);
            self.types
                .send_response(id, GetParameterTypesResponse { values })
                .map_err(|e| dds(&e))?;
            n += 1;
        }
        while let Some((id, req)) = self.describe.receive_request().map_err(|e| dds(&e))? {
            let values = each_declared(params, &req.names, |d| describe(params, d));
            self.describe
                .send_response(id, DescribeParametersResponse { values })
                .map_err(|e| dds(&e))?;
            n += 1;
        }
        while let Some((id, req)) = self.set.receive_request().map_err(|e| dds(&e))? {
            let results = req.parameter.iter().map(|p| refused(params, &p.name)).collect();
            self.set
                .send_response(id, SetParametersResponse { results })
                .map_err(|e| dds(&e))?;
            n += 1;
        }
        while let Some((id, req)) = self.set_atomic.receive_request().map_err(|e| dds(&e))? {
            // rclcpp: an empty set succeeds; else the first refusal is the answer.
            let result = req.parameter.first().map_or(
                raw::SetParametersResult {
                    successful: true,
                    reason: String::new(),
                },
                |p| refused(params, &p.name),
            );
            self.set_atomic
                .send_response(id, SetParametersAtomicallyResponse { result })
                .map_err(|e| dds(&e))?;
            n += 1;
        }
        Ok(n)
    }
}

/// Publishes every parameter on `/parameter_events` as new, once at start,
/// as rclcpp does when a node declares them (`ros2 param` tools and
/// rqt_reconfigure watch it).
pub(crate) fn announce(node: &Node, params: &Params, stamp: toddler_msgs::ros::Time, fqn: &str) {
    let event = raw::ParameterEvent {
        stamp: ros2_client::builtin_interfaces::Time::new(stamp.sec, stamp.nanosec),
        node: fqn.to_owned(),
        new_parameters: params
            .decls()
            .iter()
            .map(|d| raw::Parameter {
                name: d.name.clone(),
                value: value(params, d),
            })
            .collect(),
        changed_parameters: vec![],
        deleted_parameters: vec![],
    };
    if let Err(e) = node.publish_parameter_event(event) {
        tracing::warn!("/parameter_events: cannot announce the parameters: {e:?}");
    }
}

/// Why setting `name` is refused, in rclcpp's words.
fn refused(params: &Params, name: &str) -> raw::SetParametersResult {
    let reason = if params.decls().iter().any(|d| d.name == name) {
        format!("parameter '{name}' cannot be set because it is read-only ({READ_ONLY})")
    } else {
        format!("parameter '{name}' cannot be set because it was not declared")
    };
    raw::SetParametersResult {
        successful: false,
        reason,
    }
}

fn empty() -> raw::ParameterValue {
    raw::ParameterValue {
        ptype: raw::ParameterType::NOT_SET,
        boolean_value: false,
        int_value: 0,
        double_value: 0.0,
        string_value: String::new(),
        byte_array: vec![],
        bool_array: vec![],
        int_array: vec![],
        double_array: vec![],
        string_array: vec![],
    }
}

/// `f` of every named declaration, in the request's order; nothing at all
/// when a name is not declared, as rclcpp answers (`ros2 param get` then
/// says "Parameter not set").
fn each_declared<T>(params: &Params, names: &[String], f: impl Fn(&ParamDecl) -> T) -> Vec<T> {
    let decls: Option<Vec<&ParamDecl>> = names
        .iter()
        .map(|n| params.decls().iter().find(|d| d.name == *n))
        .collect();
    decls.map_or_else(Vec::new, |ds| ds.into_iter().map(f).collect())
}

/// The wire value of a declared parameter.
fn value(params: &Params, decl: &ParamDecl) -> raw::ParameterValue {
    let mut v = empty();
    match params.get(&decl.name).clone() {
        ParamValue::Bool(b) => (v.ptype, v.boolean_value) = (raw::ParameterType::BOOL, b),
        ParamValue::Integer(i) => (v.ptype, v.int_value) = (raw::ParameterType::INTEGER, i),
        ParamValue::Double(d) => (v.ptype, v.double_value) = (raw::ParameterType::DOUBLE, d),
        ParamValue::String(s) => (v.ptype, v.string_value) = (raw::ParameterType::STRING, s),
        ParamValue::DoubleArray(a) => (v.ptype, v.double_array) = (raw::ParameterType::DOUBLE_ARRAY, a),
    }
    v
}

fn describe(params: &Params, decl: &ParamDecl) -> raw::ParameterDescriptor {
    raw::ParameterDescriptor {
        name: decl.name.clone(),
        r#type: value(params, decl).ptype,
        description: decl.description.clone(),
        additional_constraints: String::new(),
        read_only: true,
        dynamic_typing: false,
        floating_point_range: match decl.range {
            Some(Range::Double { min, max }) => vec![raw::FloatingPointRange {
                from_value: min,
                to_value: max,
                step: 0.0,
            }],
            _ => vec![],
        },
        integer_range: match decl.range {
            Some(Range::Integer { min, max }) => vec![raw::IntegerRange {
                from_value: min,
                to_value: max,
                step: 0,
            }],
            _ => vec![],
        },
    }
}
