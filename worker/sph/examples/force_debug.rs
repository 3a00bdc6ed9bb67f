//! Force check: linear pressure in a periodic lattice box.
use aerosph_sph::backend::Backend;
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut sim = aerosph_sph::cases::sod::build(40)?;
    // overwrite: uniform rho=1, u such that p = 1 + 0.5 x
    let s = &mut sim.state;
    for i in 0..s.len() {
        let x = s.pos[i][0];
        let rho = s.rho[i];
        s.u[i] = (1.0 + 0.5 * x) / (0.4 * rho);
    }
    let mut b = aerosph_sph::CpuBackend::new();
    b.upload(&sim.state, &sim.config)?;
    b.sp()?;
    b.dc()?;
    b.hfc()?;
    let st = b.state();
    for i in 0..st.len() {
        let x = st.pos[i][0];
        if st.kind[i] == 0 && (x.abs() < 0.45) && st.pos[i][1] < 0.03 && st.pos[i][2] < 0.03 {
            println!(
                "x {:.3} rho {:.4} p {:.4} ax {:.4} expect {:.4} du {:.4}",
                x,
                st.rho[i],
                st.p[i],
                st.acc[i][0],
                -0.5 / st.rho[i],
                st.du[i]
            );
        }
    }
    Ok(())
}
