//! `ros2 param list/get/describe/set` against a running node: the
//! rcl_interfaces services the kit serves from the validated parameters.

mod common;

use std::time::{Duration, Instant};

use common::{Proc, client_kit, domain};
use ros2_client::parameters::raw::{Parameter, ParameterType, ParameterValue};
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParametersRequest, GetParametersResponse,
    ListParametersRequest, ListParametersResponse, SetParametersAtomicallyResponse, SetParametersRequest,
    SetParametersResponse,
};
use toddler_kit::Kit;

const DEMO: &str = env!("CARGO_BIN_EXE_kit_demo");

/// Sends `req` until an answer comes (the first requests go out before
/// discovery has matched the service).
fn call<Q: ros2_client::Message + Clone + 'static, P: ros2_client::Message + 'static>(
    kit: &mut Kit,
    service: &str,
    ty: &str,
    req: Q,
) -> P {
    let client = kit.client::<Q, P>(service, ty).unwrap();
    let until = Instant::now() + Duration::from_secs(20);
    // Replies go to every client on the reply topic: only one to a request
    // of this call is this call's.
    let mut ids = Vec::new();
    while Instant::now() < until {
        ids.push(client.send_request(req.clone()).unwrap());
        let again = Instant::now() + Duration::from_millis(300);
        while Instant::now() < again {
            if let Some((id, resp)) = client.receive_response().unwrap()
                && ids.contains(&id)
            {
                return resp;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    panic!("no answer from {service}");
}

#[test]
fn parameters_are_listed_read_and_described_but_not_set() {
    let d = domain(5);
    let _node = Proc::spawn(
        DEMO,
        &[
            "--ros-args",
            "-r",
            "__ns:=/ptest",
            "-p",
            "seed:=7",
            "-p",
            "label:=walk",
            "-p",
            "linger_ms:=30000",
        ],
        &d,
    );
    let mut kit = client_kit("param_client", &d);

    // The node announces its parameters on /parameter_events, as rclcpp
    // does when it declares them. ros2-client's writer is transient local
    // (rclcpp's is volatile), so this reader, which may come later, gets it.
    let topic = kit.context().get_parameter_events_topic();
    let events = kit
        .node_mut()
        .create_subscription::<ros2_client::parameters::raw::ParameterEvent>(&topic, None)
        .expect("parameter_events subscription");
    let until = Instant::now() + Duration::from_secs(30);
    let event = loop {
        assert!(
            Instant::now() < until,
            "no /parameter_events sample from /ptest/kit_demo"
        );
        match events.take() {
            Ok(Some((e, _))) if e.node == "/ptest/kit_demo" => break e,
            _ => std::thread::sleep(Duration::from_millis(20)),
        }
    };
    let new: Vec<(&str, i64, &str)> = event
        .new_parameters
        .iter()
        .map(|p| (p.name.as_str(), p.value.int_value, p.value.string_value.as_str()))
        .collect();
    assert!(
        new.contains(&("seed", 7, "")) && new.contains(&("label", 0, "walk")),
        "{new:?}"
    );
    assert!(event.changed_parameters.is_empty() && event.deleted_parameters.is_empty());

    let list: ListParametersResponse = call(
        &mut kit,
        "/ptest/kit_demo/list_parameters",
        "rcl_interfaces/srv/ListParameters",
        ListParametersRequest {
            prefixes: vec![],
            depth: 0,
        },
    );
    for name in ["seed", "rate", "label", "linger_ms", "use_sim_time"] {
        assert!(
            list.result.names.iter().any(|n| n == name),
            "{name} missing from {:?}",
            list.result.names
        );
    }

    let got: GetParametersResponse = call(
        &mut kit,
        "/ptest/kit_demo/get_parameters",
        "rcl_interfaces/srv/GetParameters",
        GetParametersRequest {
            names: vec!["seed".into(), "label".into(), "rate".into()],
        },
    );
    assert_eq!(
        (got.values[0].ptype, got.values[0].int_value),
        (ParameterType::INTEGER, 7)
    );
    assert_eq!(
        (got.values[1].ptype, got.values[1].string_value.as_str()),
        (ParameterType::STRING, "walk")
    );
    assert_eq!(
        (got.values[2].ptype, got.values[2].double_value),
        (ParameterType::DOUBLE, 0.5)
    );
    let unknown: GetParametersResponse = call(
        &mut kit,
        "/ptest/kit_demo/get_parameters",
        "rcl_interfaces/srv/GetParameters",
        GetParametersRequest {
            names: vec!["seed".into(), "nope".into()],
        },
    );
    assert!(
        unknown.values.is_empty(),
        "an undeclared name: an empty answer, as rclcpp gives"
    );
    let few: ListParametersResponse = call(
        &mut kit,
        "/ptest/kit_demo/list_parameters",
        "rcl_interfaces/srv/ListParameters",
        ListParametersRequest {
            prefixes: vec!["lin".into(), "seed".into()],
            depth: 0,
        },
    );
    assert_eq!(
        few.result.names,
        ["seed"],
        "a prefix is a name or a dotted namespace, not any start"
    );

    let desc: DescribeParametersResponse = call(
        &mut kit,
        "/ptest/kit_demo/describe_parameters",
        "rcl_interfaces/srv/DescribeParameters",
        DescribeParametersRequest {
            names: vec!["rate".into()],
        },
    );
    let rate = &desc.values[0];
    assert!(rate.read_only && rate.description.contains("rate"));
    assert_eq!(
        (
            rate.floating_point_range[0].from_value,
            rate.floating_point_range[0].to_value
        ),
        (0.0, 1.0)
    );

    let set: SetParametersResponse = call(
        &mut kit,
        "/ptest/kit_demo/set_parameters",
        "rcl_interfaces/srv/SetParameters",
        SetParametersRequest {
            parameter: ["seed", "sede"]
                .map(|name| Parameter {
                    name: name.into(),
                    value: ParameterValue {
                        ptype: ParameterType::INTEGER,
                        boolean_value: false,
                        int_value: 8,
                        double_value: 0.0,
                        string_value: String::new(),
                        byte_array: vec![],
                        bool_array: vec![],
                        int_array: vec![],
                        double_array: vec![],
                        string_array: vec![],
                    },
                })
                .into(),
        },
    );
    assert_eq!(set.results.len(), 2);
    // rclcpp's reasons, naming the parameter.
    let reason = &set.results[0].reason;
    assert!(!set.results[0].successful, "{reason}");
    assert!(
        reason.starts_with("parameter 'seed' cannot be set because it is read-only")
            && reason.contains("fixed at start"),
        "{reason}"
    );
    assert!(!set.results[1].successful);
    assert_eq!(
        set.results[1].reason,
        "parameter 'sede' cannot be set because it was not declared"
    );
    // Setting nothing at once succeeds, as in rclcpp.
    let none: SetParametersAtomicallyResponse = call(
        &mut kit,
        "/ptest/kit_demo/set_parameters_atomically",
        "rcl_interfaces/srv/SetParametersAtomically",
        SetParametersRequest { parameter: vec![] },
    );
    assert!(none.result.successful, "{}", none.result.reason);
}
