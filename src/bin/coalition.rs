//! The `coalition` command-line tool; see [`coalition::cli`] for the commands.
fn main() -> std::process::ExitCode {
    coalition::cli::main()
}
