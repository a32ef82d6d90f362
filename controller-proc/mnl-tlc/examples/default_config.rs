//! Prints the default controller configuration (Table I) as TOML:
//! `cargo run -p mnl-tlc --example default_config > my-controller.toml`
fn main() {
    print!("{}", mnl_tlc::ControllerConfig::default().to_toml());
}
