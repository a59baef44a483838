//! The command line of the examples (included by `#[path]`): `--help` or `-h` prints the usage;
//! a bad argument or a failure prints the error and the usage, exit code 2.

/// Runs `run` unless `--help` asked for the usage (`None`); its error ends the process with
/// exit code 2.
pub fn run_or_usage<T>(
    usage: &str,
    run: impl FnOnce() -> Result<T, Box<dyn std::error::Error>>,
) -> Option<T> {
    if std::env::args().skip(1).any(|a| a == "--help" || a == "-h") {
        println!("{usage}");
        return None;
    }
    match run() {
        Ok(v) => Some(v),
        Err(e) => {
            eprintln!("error: {e}\n{usage}");
            std::process::exit(2);
        }
    }
}
