//! The SPH solver (seed paper §2.1–2.4).
