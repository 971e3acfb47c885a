//! The `robot-agent` binary: see [`manyhands_agent::cli`].

fn main() -> std::process::ExitCode {
    manyhands_agent::cli::main()
}
