//! The `fleet` binary: see [`manyhands_deploy::cli`].

fn main() -> std::process::ExitCode {
    manyhands_deploy::cli::main()
}
