use clap::Parser;

fn main() -> std::process::ExitCode {
    // Before anything is parsed or written: a SIGTERM in the first milliseconds must not kill a
    // run whose log is being created.
    if let Err(e) = safeflight::signals::install() {
        eprintln!("warning: {e}");
    }
    safeflight::cli::main_with(safeflight::cli::Cli::parse())
}
