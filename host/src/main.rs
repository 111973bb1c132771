//! The `pitchvision` binary; see [`pitchvision_host::cli`].

fn main() -> std::process::ExitCode {
    pitchvision_host::cli::main()
}
