//! Runs one validation case on the CPU backend and prints its summary:
//! `cargo run --release -p aerosph-sph --example case -- sod [resolution] [t_end]`.
//! (The full CLI is `aerosph-worker case`; this keeps the solver's own
//! build light.)

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map(String::as_str).unwrap_or("sod");
    let opts = aerosph_sph::cases::CaseOptions {
        resolution: args.get(1).map(|s| s.parse()).transpose()?,
        t_end: args.get(2).map(|s| s.parse()).transpose()?,
    };
    let mut backend = aerosph_sph::CpuBackend::new();
    let out = aerosph_sph::cases::run(name, &opts, &mut backend)?;
    if let Some(dir) = args.get(3) {
        out.write(std::path::Path::new(dir))?;
    }
    println!("{}", serde_json::to_string_pretty(&out.summary_json())?);
    Ok(())
}
