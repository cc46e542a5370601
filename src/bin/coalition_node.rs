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
use std::thread::JoinHandle;

use coalition::app::params::{self, LogLevel};
use coalition::ros::args::{RosArgs, RosEnv, USAGE};
use coalition::ros::names::{check_node_name, normalize_namespace, DEFAULT_NODE_NAME};
use coalition::ros::node::{run, Settings};
use log::{error, info};
use signal_hook::iterator::{Handle, Signals};

/// The default filter: the node's own lines at info; the middleware
/// (RustDDS, ros2-client) only for errors, since their warnings at a normal
/// start (message sizes, discovery chatter) say nothing to a user.
const DEFAULT_FILTER: &str = "info,rustdds=error,ros2_client=error";

/// `RUST_LOG` when set (a full env_logger filter), else [`DEFAULT_FILTER`];
/// `--log-level LEVEL` then sets the node's level and `--log-level
/// rustdds:=LEVEL` (or `ros2_client:=`) a library's.
fn init_logging(level: Option<LogLevel>, libraries: &[(String, LogLevel)]) {
    let mut b =
        env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(DEFAULT_FILTER));
    if let Some(l) = level {
        b.filter_level(l.filter())
            .filter_module("rustdds", log::LevelFilter::Error)
            .filter_module("ros2_client", log::LevelFilter::Error);
    }
    for (lib, l) in libraries {
        b.filter_module(lib, l.filter());
    }
    b.init();
}

/// What stops the node before it runs: a message for the user, or the help.
enum Stop {
    Help,
    Bad(String),
}

/// The node's settings from the command line, the environment and the
/// parameter files (logging is set up on the way).
fn settings() -> Result<Settings, Stop> {
    let bad = |e: &dyn std::fmt::Display| Stop::Bad(e.to_string());
    let args =
        RosArgs::parse(std::env::args().skip(1)).map_err(|e| Stop::Bad(format!("{e}\n{USAGE}")))?;
    if args.help {
        return Err(Stop::Help);
    }
    init_logging(args.log_level, &args.library_levels);
    let env = RosEnv::from_process().map_err(|e| bad(&e))?;
    let name = args.node_name(DEFAULT_NODE_NAME);
    check_node_name(&name).map_err(|e| Stop::Bad(format!("-r __node: {e}")))?;
    let namespace = normalize_namespace(&args.namespace(DEFAULT_NODE_NAME, &name))
        .map_err(|e| Stop::Bad(format!("-r __ns: {e}")))?;
    let files = params::read_files(&args.params_files).map_err(|e| bad(&e))?;
    let values = params::load(&files, &args.params, &namespace, &name).map_err(|e| bad(&e))?;
    Ok(Settings {
        remaps: args.topic_remaps(DEFAULT_NODE_NAME, &name),
        name,
        namespace,
        env,
        params: values,
    })
}

/// A thread that sends on `tx` at the first SIGINT or SIGTERM and exits the
/// process at the second.
fn watch_signals(tx: smol::channel::Sender<()>) -> std::io::Result<(Handle, JoinHandle<()>)> {
    let mut signals = Signals::new([signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM])?;
    let handle = signals.handle();
    let watcher = std::thread::spawn(move || {
        for (seen, sig) in signals.forever().enumerate() {
            if seen == 0 {
                info!("signal {sig} received: stopping");
                let _ = tx.try_send(());
            } else {
                eprintln!("coalition_node: second signal, exiting now");
                std::process::exit(1);
            }
        }
    });
    Ok((handle, watcher))
}

fn main() -> ExitCode {
    let settings = match settings() {
        Ok(s) => s,
        Err(Stop::Help) => {
            println!("{USAGE}");
            return ExitCode::SUCCESS;
        }
        Err(Stop::Bad(msg)) => {
            eprintln!("coalition_node: {msg}");
            return ExitCode::from(2);
        }
    };
    let (tx, rx) = smol::channel::bounded::<()>(1);
    let (handle, watcher) = match watch_signals(tx) {
        Ok(w) => w,
        Err(e) => {
            error!("cannot install the signal handlers: {e}");
            return ExitCode::from(1);
        }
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
