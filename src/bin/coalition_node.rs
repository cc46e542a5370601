//! `coalition_node`: the coalition formation node (ROS 2 Jazzy graph, on
//! ros2-client / RustDDS).
//!
//! ```text
//! coalition_node --ros-args --params-file params/coalition_node.yaml -p algorithm:=nsga2 \
//!     -r __node:=planner -r __ns:=/team1
//! ```
//!
//! Exit codes: 0 after SIGINT/SIGTERM, 2 for a bad command line, environment
//! or parameter, 1 when the node cannot start.
use std::process::ExitCode;

use coalition::ros::args::{RosArgs, RosEnv, USAGE};
use coalition::ros::names::{check_node_name, normalize_namespace, DEFAULT_NODE_NAME};
use coalition::ros::node::{run, Settings};
use coalition::ros::params;
use log::{error, info};

/// The default filter: the node's own lines at info; the middleware
/// (RustDDS, ros2-client) only for errors, since their warnings at a normal
/// start (message sizes, discovery chatter) say nothing to a user.
const DEFAULT_FILTER: &str = "info,rustdds=error,ros2_client=error";

fn level_filter(l: &str) -> log::LevelFilter {
    match l {
        "debug" => log::LevelFilter::Debug,
        "warn" => log::LevelFilter::Warn,
        "error" | "fatal" => log::LevelFilter::Error,
        _ => log::LevelFilter::Info,
    }
}

/// `RUST_LOG` when set (a full env_logger filter), else [`DEFAULT_FILTER`];
/// `--log-level LEVEL` then sets the node's level and `--log-level
/// rustdds:=LEVEL` (or `ros2_client:=`) a library's.
fn init_logging(level: Option<&str>, libraries: &[(String, String)]) {
    let mut b =
        env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(DEFAULT_FILTER));
    if let Some(l) = level {
        b.filter_level(level_filter(l))
            .filter_module("rustdds", log::LevelFilter::Error)
            .filter_module("ros2_client", log::LevelFilter::Error);
    }
    for (lib, l) in libraries {
        b.filter_module(lib, level_filter(l));
    }
    b.init();
}

fn fail(msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("coalition_node: {msg}");
    ExitCode::from(2)
}

fn main() -> ExitCode {
    let args = match RosArgs::parse(std::env::args().skip(1)) {
        Ok(a) => a,
        Err(e) => return fail(format!("{e}\n{USAGE}")),
    };
    if args.help {
        println!("{USAGE}");
        return ExitCode::SUCCESS;
    }
    init_logging(args.log_level.as_deref(), &args.library_levels);
    let env = match RosEnv::from_process() {
        Ok(e) => e,
        Err(e) => return fail(e),
    };
    let name = args.node_name(DEFAULT_NODE_NAME);
    if let Err(e) = check_node_name(&name) {
        return fail(format!("-r __node: {e}"));
    }
    let namespace = match normalize_namespace(&args.namespace(DEFAULT_NODE_NAME, &name)) {
        Ok(ns) => ns,
        Err(e) => return fail(format!("-r __ns: {e}")),
    };
    let files = match params::read_files(&args.params_files) {
        Ok(f) => f,
        Err(e) => return fail(e),
    };
    let values = match params::load(&files, &args.params, &namespace, &name) {
        Ok(p) => p,
        Err(e) => return fail(e),
    };
    let (tx, rx) = smol::channel::bounded::<()>(1);
    let mut signals = match signal_hook::iterator::Signals::new([
        signal_hook::consts::SIGINT,
        signal_hook::consts::SIGTERM,
    ]) {
        Ok(s) => s,
        Err(e) => {
            error!("cannot install the signal handlers: {e}");
            return ExitCode::from(1);
        }
    };
    let handle = signals.handle();
    let watcher = std::thread::spawn(move || {
        let mut seen = 0;
        for sig in signals.forever() {
            seen += 1;
            if seen == 1 {
                info!("signal {sig} received: stopping");
                let _ = tx.try_send(());
            } else {
                eprintln!("coalition_node: second signal, exiting now");
                std::process::exit(1);
            }
        }
    });
    let settings = Settings {
        remaps: args.topic_remaps(DEFAULT_NODE_NAME, &name),
        name,
        namespace,
        env,
        params: values,
    };
    let result = run(settings, rx);
    handle.close();
    let _ = watcher.join();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            error!("{e}");
            ExitCode::from(1)
        }
    }
}
