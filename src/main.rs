//! The `heli` binary: parse the command line, run, map the outcome to an exit code.
//!
//! Exit codes (ripgrep style): 0 success, 1 a check failed (e.g. a tolerance
//! exceeded), 2 a usage or input error, 3 a runtime failure (a host died, a
//! numerical failure).

fn main() -> std::process::ExitCode {
    heli::cli::main()
}
