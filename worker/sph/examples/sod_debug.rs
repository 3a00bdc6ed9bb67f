//! Sod variants for diagnosis (prints L1 errors): conductivity on/off, AV.
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let res: u32 = a[0].parse()?;
    let t: f64 = a[1].parse()?;
    let ac: f32 = a[2].parse()?;
    let amin: f32 = a[3].parse()?;
    let hf: f32 = std::env::var("HF")
        .map(|v| v.parse().unwrap())
        .unwrap_or(1.3);
    let mut sim = aerosph_sph::cases::sod::build_with(res, hf)?;
    sim.config.physics.conductivity = ac;
    if std::env::var("FIXH").is_ok() {
        sim.config.physics.adapt_h = false;
    }
    if let Ok(v) = std::env::var("CFL") {
        sim.config.time.cfl = v.parse()?;
    }
    sim.config.physics.viscosity.alpha_min = amin;
    let mut b = aerosph_sph::CpuBackend::new();
    let s = sim.run(&mut b, t, &mut aerosph_sph::observer::NullObserver)?;
    let e = aerosph_sph::cases::sod::measure(&sim.state, res, t);
    println!(
        "steps {} l1 rho {:.4} vx {:.4} p {:.4}",
        s.steps, e.l1_rho, e.l1_vx, e.l1_p
    );
    for r in e
        .profile
        .rows
        .iter()
        .filter(|r| r[0] > -0.15 && r[0] < 0.25)
    {
        println!("{:.3} {:.4} {:.4} {:.4}", r[0], r[1], r[2], r[3]);
    }
    Ok(())
}
