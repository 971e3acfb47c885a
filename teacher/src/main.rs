//! The `teacher` binary: see [`manyhands_teacher::cli`].

fn main() -> std::process::ExitCode {
    manyhands_teacher::cli::main()
}
