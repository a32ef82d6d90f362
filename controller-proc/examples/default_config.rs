//! Prints the default controller configuration (Table I) as TOML:
//! `cargo run -p controller-proc --example default_config > my-controller.toml`
fn main() {
    print!("{}", controller_proc::ControllerConfig::default().to_toml());
}
