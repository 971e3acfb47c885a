//! The `world` binary: see [`manyhands_world::cli`].

fn main() -> std::process::ExitCode {
    manyhands_world::cli::main()
}
