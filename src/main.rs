//! The `weld` binary: see [`weld::cli`].

fn main() -> std::process::ExitCode {
    weld::cli::main()
}
