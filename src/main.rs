//! The `ghv` command line (being built: see the issues).

fn main() {
    eprintln!("ghv: no command yet");
    std::process::exit(2);
}
