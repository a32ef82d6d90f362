//! `vessel iox2-config`: the iceoryx2 configuration with which iceoryx2's own tools (the
//! `iox2` CLI) see the set of a namespace.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use services::ServiceNames;

#[derive(Args)]
pub struct Iox2ConfigArgs {
    /// Service namespace of the set.
    #[arg(long, value_name = "NAME", default_value = services::service_names::DEFAULT_NAMESPACE)]
    namespace: String,
    /// Write it here (e.g. config/iceoryx2.toml in the folder you run `iox2` from);
    /// without it, print it.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

pub fn run(args: Iox2ConfigArgs) -> Result<()> {
    let names = ServiceNames::new(&args.namespace)?;
    let text = runtime::ipc::iceoryx_config_file(&names);
    match &args.out {
        Some(path) => std::fs::write(path, text)
            .with_context(|| format!("cannot write {}", path.display()))?,
        None => print!("{text}"),
    }
    Ok(())
}
