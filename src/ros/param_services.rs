//! The six `rcl_interfaces` parameter services of the node (`ros2 param
//! list/get/set/describe/dump/load`), served here instead of by ros2-client,
//! whose `describe_parameters` knows no descriptions, ranges or read-only
//! flags.
//!
//! Values and sets still go through ros2-client's parameter store
//! ([`Node::get_parameter`], [`Node::set_parameter`]): its validator and set
//! action (see [`super::node`]) check every value with the node's rules, and
//! it publishes `/parameter_events`. Descriptions come from
//! [`super::param_descriptors`]. A read-only parameter is refused like any
//! value the rules refuse, with the reason (by the validator).
use futures::StreamExt;
use log::{debug, warn};
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
    GetParameterTypesResponse, GetParametersRequest, GetParametersResponse, ListParametersRequest,
    ListParametersResponse, ListParametersResult, SetParametersAtomicallyResponse,
    SetParametersRequest, SetParametersResponse,
};
use ros2_client::{Message, Name, Node, ParameterValue, Server, ServiceMapping, ServiceTypeName};

use super::param_descriptors;
use super::qos;
use super::start_error::StartError;

type Srv<Req, Resp> = Server<Req, Resp>;

/// The six servers.
pub struct ParamServices {
    get: Srv<GetParametersRequest, GetParametersResponse>,
    types: Srv<GetParameterTypesRequest, GetParameterTypesResponse>,
    set: Srv<SetParametersRequest, SetParametersResponse>,
    atomically: Srv<SetParametersRequest, SetParametersAtomicallyResponse>,
    list: Srv<ListParametersRequest, ListParametersResponse>,
    describe: Srv<DescribeParametersRequest, DescribeParametersResponse>,
}

fn server<Req, Resp>(node: &mut Node, service: &str, ty: &str) -> Result<Srv<Req, Resp>, StartError>
where
    Req: Message + Clone + 'static,
    Resp: Message + 'static,
{
    let fqn = node.fully_qualified_name();
    let name = Name::new(&fqn, service).map_err(|e| StartError::name("service", service, &e))?;
    node.create_server(
        ServiceMapping::Enhanced,
        &name,
        &ServiceTypeName::new("rcl_interfaces", ty),
        qos::services(),
        qos::services(),
    )
    .map_err(|e| StartError::middleware(format!("create the service {fqn}/{service}"))(&e))
}

impl ParamServices {
    /// Creates the servers `<node>/get_parameters` ... on `node` (whose
    /// own parameter services must be off).
    pub fn create(node: &mut Node) -> Result<ParamServices, StartError> {
        Ok(ParamServices {
            get: server(node, "get_parameters", "GetParameters")?,
            types: server(node, "get_parameter_types", "GetParameterTypes")?,
            set: server(node, "set_parameters", "SetParameters")?,
            atomically: server(node, "set_parameters_atomically", "SetParametersAtomically")?,
            list: server(node, "list_parameters", "ListParameters")?,
            describe: server(node, "describe_parameters", "DescribeParameters")?,
        })
    }

    /// Answers requests until the futures are dropped (never returns).
    pub async fn run(&self, node: &Node) {
        futures::join!(
            serve(&self.get, |r| get(node, r)),
            serve(&self.types, |r| types(node, r)),
            serve(&self.set, |r| set(node, r)),
            serve(&self.atomically, |r| atomically(node, r)),
            serve(&self.list, |r| list(node, r)),
            serve(&self.describe, |r| describe(node, r)),
        );
    }
}

async fn serve<Req, Resp>(server: &Srv<Req, Resp>, answer: impl Fn(Req) -> Resp)
where
    Req: Message + Clone + 'static,
    Resp: Message + 'static,
{
    let mut requests = server.receive_request_stream();
    while let Some(r) = requests.next().await {
        match r {
            Ok((id, req)) => {
                if let Err(e) = server.async_send_response(id, answer(req)).await {
                    warn!("parameter service: cannot send a response: {e:?}");
                }
            }
            Err(e) => debug!("parameter service: bad request: {e:?}"),
        }
    }
}

fn get(node: &Node, r: GetParametersRequest) -> GetParametersResponse {
    let values = r
        .names
        .iter()
        .map(|n| {
            node.get_parameter(n)
                .unwrap_or(ParameterValue::NotSet)
                .into()
        })
        .collect();
    GetParametersResponse { values }
}

fn types(node: &Node, r: GetParameterTypesRequest) -> GetParameterTypesResponse {
    let values = r
        .names
        .iter()
        .map(|n| {
            let v = node.get_parameter(n).unwrap_or(ParameterValue::NotSet);
            ParameterValue::to_parameter_type_raw(&v)
        })
        .collect();
    GetParameterTypesResponse { values }
}

/// Sets one parameter through the store, whose validator applies the rules
/// (a read-only parameter included).
fn set_one(node: &Node, p: raw::Parameter) -> raw::SetParametersResult {
    let (successful, reason) = match node.set_parameter(&p.name, p.value.into()) {
        Ok(()) => (true, String::new()),
        Err(reason) => (false, reason),
    };
    raw::SetParametersResult { successful, reason }
}

fn set(node: &Node, r: SetParametersRequest) -> SetParametersResponse {
    SetParametersResponse {
        results: r.parameter.into_iter().map(|p| set_one(node, p)).collect(),
    }
}

/// All or nothing: every value is set in order, and on the first refusal
/// the ones already set are put back (each restore passes the rules, since
/// it was the value before).
fn atomically(node: &Node, r: SetParametersRequest) -> SetParametersAtomicallyResponse {
    let mut before: Vec<(String, ParameterValue)> = Vec::new();
    for p in r.parameter {
        let old = node.get_parameter(&p.name);
        let name = p.name.clone();
        let result = set_one(node, p);
        if !result.successful {
            for (n, v) in before.into_iter().rev() {
                if let Err(e) = node.set_parameter(n.as_str(), v) {
                    warn!("cannot restore parameter {n} after a refused atomic set: {e}");
                }
            }
            return SetParametersAtomicallyResponse { result };
        }
        if let Some(v) = old {
            before.push((name, v));
        }
    }
    SetParametersAtomicallyResponse {
        result: raw::SetParametersResult {
            successful: true,
            reason: String::new(),
        },
    }
}

/// rclcpp's semantics: no prefixes lists names within `depth` dots (0:
/// any); a prefix lists itself and the names under `prefix.`.
fn list(node: &Node, r: ListParametersRequest) -> ListParametersResponse {
    let within = |s: &str| r.depth == 0 || (s.matches('.').count() as u64) < r.depth;
    let mut names: Vec<String> = node
        .list_parameters()
        .into_iter()
        .filter(|n| {
            (r.prefixes.is_empty() && within(n))
                || r.prefixes.iter().any(|p| {
                    n == p
                        || n.strip_prefix(p.as_str())
                            .and_then(|rest| rest.strip_prefix('.'))
                            .is_some_and(within)
                })
        })
        .collect();
    names.sort();
    let mut prefixes: Vec<String> = names
        .iter()
        .filter_map(|n| n.rsplit_once('.').map(|(p, _)| p.to_string()))
        .collect();
    prefixes.dedup();
    ListParametersResponse {
        result: ListParametersResult { names, prefixes },
    }
}

fn describe(node: &Node, r: DescribeParametersRequest) -> DescribeParametersResponse {
    let values = r
        .names
        .iter()
        .map(|n| param_descriptors::describe(n, node.get_parameter(n).as_ref()))
        .collect();
    DescribeParametersResponse { values }
}
