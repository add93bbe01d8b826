//! `strokectl`: the telemetry client (the daemon and its socket arrive with a later issue).
fn main() {
    eprintln!("strokectl: the telemetry socket is not implemented yet (issue 5)");
    std::process::exit(2);
}
