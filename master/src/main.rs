//! The `master` binary: see [`manyhands_master::cli`].

fn main() -> std::process::ExitCode {
    manyhands_master::cli::main()
}
