// HFC: accelerations, energy and density rates of gas particles, and the
// velocity-gradient measures (∇·v, |∇×v|, |S|) the switches use next step;
// mirrors aerosph-sph cpu/hfc.rs term by term. One thread per particle of
// the cell-sorted order, so neighbours of consecutive threads are the same
// few contiguous ranges and their loads hit L1/L2.

extern "C" __global__ void __launch_bounds__(128)
hfc_rates(int n, P p, Grid g, Phys ph, const u32* __restrict__ cell_start) {
    int i = blockIdx.x * blockDim.x + threadIdx.x;
    int n_live = (int)cell_start[g.n_cells];
    if (i >= n || i >= n_live) return;
    u8 ki = p.kind[i];
    if (ki != T_GAS) {
        // Zero rates; a fixed particle's acc/drho/du slots hold its wall
        // velocities and are left alone.
        if (ki != T_FIXED) {
            p.ax[i] = 0.0f; p.ay[i] = 0.0f; p.az[i] = 0.0f;
            p.drho[i] = 0.0f; p.du[i] = 0.0f;
        }
        p.div_v[i] = 0.0f; p.shear[i] = 0.0f; p.vort[i] = 0.0f;
        return;
    }
    const float xi = p.x[i], yi = p.y[i], zi = p.z[i];
    const float vi0 = p.vx[i], vi1 = p.vy[i], vi2 = p.vz[i];
    const float hi = h_of(p, ph, i);
    const float rhoi = p.rho[i];
    const float ppi = p.p_pert[i] / (rhoi * rhoi);
    const float pfull = (float)((1.4 - 1.0) * (double)rhoi * (double)p.u[i]);
    const float pfi = pfull / (rhoi * rhoi);
    const float ci = p.sound[i];
    const float ui = p.u[i];
    const float alphai = p.alpha[i];
    const float fi = p.fb[i];
    const float nui = p.nu[i];
    const float mui = rhoi * nui;
    const float pperti = p.p_pert[i];
    const float rpi = p.rho_pert[i];
    float a0 = 0.0f, a1 = 0.0f, a2 = 0.0f;
    float drho = 0.0f, du = 0.0f;
    float g00 = 0.0f, g01 = 0.0f, g02 = 0.0f;
    float g10 = 0.0f, g11 = 0.0f, g12 = 0.0f;
    float g20 = 0.0f, g21 = 0.0f, g22 = 0.0f;
    for_neighbours(g, cell_start, xi, yi, zi, [&](int j) {
        if (j == i) return;
        float hij = 0.5f * (hi + h_of(p, ph, j));
        float d0 = min_image(g, 0, xi - p.x[j]);
        float d1 = min_image(g, 1, yi - p.y[j]);
        float d2 = min_image(g, 2, zi - p.z[j]);
        float r2 = d0 * d0 + d1 * d1 + d2 * d2;
        if (r2 >= 4.0f * hij * hij || r2 == 0.0f) return;
        float r = sqrtf(r2);
        float fw = kernel_grad_inv(r, 1.0f / hij);
        float gw0 = d0 * fw, gw1 = d1 * fw, gw2 = d2 * fw;
        float mj = p.mass[j];
        float rhoj = p.rho[j];
        u8 kj = p.kind[j];
        bool is_wall = kj == T_FIXED;
        float vj0, vj1, vj2;
        if (is_wall) { vj0 = p.ax[j]; vj1 = p.ay[j]; vj2 = p.az[j]; }
        else { vj0 = p.vx[j]; vj1 = p.vy[j]; vj2 = p.vz[j]; }
        float vij0 = vi0 - vj0, vij1 = vi1 - vj1, vij2 = vi2 - vj2;
        float vdotr = vij0 * d0 + vij1 * d1 + vij2 * d2;
        float vdotg = vij0 * gw0 + vij1 * gw1 + vij2 * gw2;

        float pperj = p.p_pert[j];
        float coef = ppi + pperj / (rhoj * rhoj);
        du += mj * pfi * vdotg;
        drho += mj * vdotg;

        float alphaj = p.alpha[j];
        if (vdotr < 0.0f && (alphai > 0.0f || alphaj > 0.0f)) {
            float alpha = is_wall ? alphai : 0.5f * (alphai + alphaj);
            float fbb = is_wall ? fi : 0.5f * (fi + p.fb[j]);
            float mu = hij * vdotr / (r2 + 0.01f * hij * hij);
            float cij = 0.5f * (ci + p.sound[j]);
            float rhoij = 0.5f * (rhoi + rhoj);
            float pi_ij = fbb * (-alpha * cij * mu + ph.beta_ratio * alpha * mu * mu) / rhoij;
            coef += pi_ij;
            du += 0.5f * mj * pi_ij * vdotg;
        }
        a0 -= mj * coef * gw0;
        a1 -= mj * coef * gw1;
        a2 -= mj * coef * gw2;

        if (!is_wall) {
            float rhoij = 0.5f * (rhoi + rhoj);
            if (ph.alpha_u > 0.0f) {
                float vsig = sqrtf(fabsf(pperti - pperj) / rhoij);
                du += mj * ph.alpha_u * vsig * (ui - p.u[j]) / rhoij * fw * r;
            }
            if (ph.delta > 0.0f) {
                float cij = 0.5f * (ci + p.sound[j]);
                drho += -2.0f * ph.delta * hij * cij * (p.rho_pert[j] - rpi) * fw * mj / rhoj;
            }
        }

        bool slip_wall = is_wall && (p.flags[j] & FLAG_SLIP_WALL);
        float vv0, vv1, vv2;
        if (is_wall) { vv0 = p.drho[j]; vv1 = p.du[j]; vv2 = p.fb[j]; }
        else { vv0 = vj0; vv1 = vj1; vv2 = vj2; }
        float vvij0 = vi0 - vv0, vvij1 = vi1 - vv1, vvij2 = vi2 - vv2;
        if (ph.viscous && !slip_wall) {
            float muj = is_wall ? mui : rhoj * p.nu[j];
            float k = mj * (mui + muj) / (rhoi * rhoj) * fw * r2 / (r2 + 0.01f * hij * hij);
            a0 += k * vvij0;
            a1 += k * vvij1;
            a2 += k * vvij2;
            float heat = 0.0f;
            heat += k * vvij0 * vvij0;
            heat += k * vvij1 * vvij1;
            heat += k * vvij2 * vvij2;
            du -= 0.5f * heat;
        }

        float vg0 = slip_wall ? vij0 : vvij0;
        float vg1 = slip_wall ? vij1 : vvij1;
        float vg2 = slip_wall ? vij2 : vvij2;
        float vol = mj / rhoj;
        g00 -= vol * vg0 * gw0; g01 -= vol * vg0 * gw1; g02 -= vol * vg0 * gw2;
        g10 -= vol * vg1 * gw0; g11 -= vol * vg1 * gw1; g12 -= vol * vg1 * gw2;
        g20 -= vol * vg2 * gw0; g21 -= vol * vg2 * gw1; g22 -= vol * vg2 * gw2;
    });
    if (ph.with_ref) a2 -= ph.g * rpi / rhoi;
    else a2 -= ph.g;
    float div = g00 + g11 + g22;
    float wx = g21 - g12;
    float wy = g02 - g20;
    float wz = g10 - g01;
    float ss = 0.0f;
    float s;
    s = g00; ss += s * s;
    s = 0.5f * (g01 + g10); ss += s * s;
    s = 0.5f * (g02 + g20); ss += s * s;
    s = 0.5f * (g10 + g01); ss += s * s;
    s = g11; ss += s * s;
    s = 0.5f * (g12 + g21); ss += s * s;
    s = 0.5f * (g20 + g02); ss += s * s;
    s = 0.5f * (g21 + g12); ss += s * s;
    s = g22; ss += s * s;
    p.ax[i] = a0; p.ay[i] = a1; p.az[i] = a2;
    p.drho[i] = ph.continuity ? drho : 0.0f;
    p.du[i] = du;
    p.div_v[i] = div;
    p.shear[i] = sqrtf(2.0f * ss);
    p.vort[i] = sqrtf(wx * wx + wy * wy + wz * wz);
}
