//! Exact solution of the Riemann problem for an ideal gas (Toro 2009, ch. 4):
//! the reference the Sod case is measured against.

/// A primitive state (density, velocity, pressure).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Primitive {
    pub rho: f64,
    pub u: f64,
    pub p: f64,
}

#[derive(Debug, Clone, Copy)]
pub struct RiemannSolution {
    pub left: Primitive,
    pub right: Primitive,
    pub gamma: f64,
    pub p_star: f64,
    pub u_star: f64,
}

fn sound(s: &Primitive, g: f64) -> f64 {
    (g * s.p / s.rho).sqrt()
}

/// Toro's f_K(p) and its derivative.
fn pressure_function(p: f64, s: &Primitive, g: f64) -> (f64, f64) {
    let c = sound(s, g);
    if p > s.p {
        let a = 2.0 / ((g + 1.0) * s.rho);
        let b = (g - 1.0) / (g + 1.0) * s.p;
        let q = (a / (p + b)).sqrt();
        ((p - s.p) * q, q * (1.0 - 0.5 * (p - s.p) / (p + b)))
    } else {
        let e = (g - 1.0) / (2.0 * g);
        let f = 2.0 * c / (g - 1.0) * ((p / s.p).powf(e) - 1.0);
        let df = 1.0 / (s.rho * c) * (p / s.p).powf(-(g + 1.0) / (2.0 * g));
        (f, df)
    }
}

impl RiemannSolution {
    /// Solves for the star state by Newton iteration on p*.
    pub fn new(left: Primitive, right: Primitive, gamma: f64) -> RiemannSolution {
        let du = right.u - left.u;
        let mut p = 0.5 * (left.p + right.p).max(1e-12);
        for _ in 0..100 {
            let (fl, dfl) = pressure_function(p, &left, gamma);
            let (fr, dfr) = pressure_function(p, &right, gamma);
            let next = (p - (fl + fr + du) / (dfl + dfr)).max(1e-14);
            let change = 2.0 * (next - p).abs() / (next + p);
            p = next;
            if change < 1e-14 {
                break;
            }
        }
        let (fl, _) = pressure_function(p, &left, gamma);
        let (fr, _) = pressure_function(p, &right, gamma);
        let u = 0.5 * (left.u + right.u) + 0.5 * (fr - fl);
        RiemannSolution {
            left,
            right,
            gamma,
            p_star: p,
            u_star: u,
        }
    }

    /// The state at similarity coordinate ξ = (x − x₀)/t.
    pub fn sample(&self, xi: f64) -> Primitive {
        let g = self.gamma;
        let (ps, us) = (self.p_star, self.u_star);
        if xi <= us {
            let l = &self.left;
            let cl = sound(l, g);
            if ps > l.p {
                let sl =
                    l.u - cl * ((g + 1.0) / (2.0 * g) * ps / l.p + (g - 1.0) / (2.0 * g)).sqrt();
                if xi <= sl {
                    *l
                } else {
                    let r = ps / l.p;
                    let gr = (g - 1.0) / (g + 1.0);
                    Primitive {
                        rho: l.rho * (r + gr) / (gr * r + 1.0),
                        u: us,
                        p: ps,
                    }
                }
            } else {
                let shl = l.u - cl;
                let cs = cl * (ps / l.p).powf((g - 1.0) / (2.0 * g));
                let stl = us - cs;
                if xi <= shl {
                    *l
                } else if xi > stl {
                    Primitive {
                        rho: l.rho * (ps / l.p).powf(1.0 / g),
                        u: us,
                        p: ps,
                    }
                } else {
                    let c = 2.0 / (g + 1.0) * (cl + (g - 1.0) / 2.0 * (l.u - xi));
                    let u = 2.0 / (g + 1.0) * (cl + (g - 1.0) / 2.0 * l.u + xi);
                    let rho = l.rho * (c / cl).powf(2.0 / (g - 1.0));
                    Primitive {
                        rho,
                        u,
                        p: l.p * (c / cl).powf(2.0 * g / (g - 1.0)),
                    }
                }
            }
        } else {
            let r = &self.right;
            let cr = sound(r, g);
            if ps > r.p {
                let sr =
                    r.u + cr * ((g + 1.0) / (2.0 * g) * ps / r.p + (g - 1.0) / (2.0 * g)).sqrt();
                if xi >= sr {
                    *r
                } else {
                    let q = ps / r.p;
                    let gr = (g - 1.0) / (g + 1.0);
                    Primitive {
                        rho: r.rho * (q + gr) / (gr * q + 1.0),
                        u: us,
                        p: ps,
                    }
                }
            } else {
                let shr = r.u + cr;
                let cs = cr * (ps / r.p).powf((g - 1.0) / (2.0 * g));
                let str_ = us + cs;
                if xi >= shr {
                    *r
                } else if xi < str_ {
                    Primitive {
                        rho: r.rho * (ps / r.p).powf(1.0 / g),
                        u: us,
                        p: ps,
                    }
                } else {
                    let c = 2.0 / (g + 1.0) * (cr - (g - 1.0) / 2.0 * (r.u - xi));
                    let u = 2.0 / (g + 1.0) * (-cr + (g - 1.0) / 2.0 * r.u + xi);
                    let rho = r.rho * (c / cr).powf(2.0 / (g - 1.0));
                    Primitive {
                        rho,
                        u,
                        p: r.p * (c / cr).powf(2.0 * g / (g - 1.0)),
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sod_star_state_matches_toro() {
        let s = RiemannSolution::new(
            Primitive {
                rho: 1.0,
                u: 0.0,
                p: 1.0,
            },
            Primitive {
                rho: 0.125,
                u: 0.0,
                p: 0.1,
            },
            1.4,
        );
        // Toro test 1: p* = 0.30313, u* = 0.92745.
        assert!((s.p_star - 0.30313).abs() < 1e-5, "{}", s.p_star);
        assert!((s.u_star - 0.92745).abs() < 1e-5, "{}", s.u_star);
        // Post-shock density 0.26557, star-left 0.42632.
        assert!((s.sample(1.5).rho - 0.26557).abs() < 1e-4);
        assert!((s.sample(0.5).rho - 0.42632).abs() < 1e-4);
        assert_eq!(s.sample(-2.0).rho, 1.0);
        assert_eq!(s.sample(2.0).rho, 0.125);
    }
}
