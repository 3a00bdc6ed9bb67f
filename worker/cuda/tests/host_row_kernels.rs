//! The real `dc_walls` and `hfc_rates` (kernels/dc.cu, kernels/hfc.cu) on
//! the host, compiled as plain C++ by `tests/host/row_kernels.cpp` with
//! each block's threads run as threads and its warps emulated: once with
//! the per-lane walk (`ROW_WALK=0`) and once with the warp-row walk
//! (`ROW_WALK=1`), on the same random state of gas, wall, inflow and
//! outflow particles. Both walks sum each particle's neighbours in the same
//! order, so every output array must agree to the bit. No GPU needed, only
//! a C++ compiler (`$CXX`, else `c++`); where there is none the test says
//! SKIPPED, or fails in CI.

mod support;

use std::time::Duration;

#[test]
fn both_walks_give_the_kernels_bit_identical_rates() {
    let Some(support::HostProgram { cxx, src, dir }) = support::host_program("row_kernels") else {
        return;
    };
    let mut dumps = Vec::new();
    for walk in [0, 1] {
        let bin = dir.join(format!("row-kernels-{walk}"));
        let dump = dir.join(format!("state-{walk}.bin"));
        // The host has no MUFU approximations (the shim divides exactly), and
        // the walks, not the arithmetic, are compared: both builds round as
        // the CPU does.
        let defines = [format!("ROW_WALK={walk}"), "HFC_FAST_MATH=0".into()];
        support::build(&cxx, &src, &bin, &defines);
        let out = support::run(&bin, &[&dump], Duration::from_secs(300));
        let line = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(
            out.status.success(),
            "ROW_WALK={walk}: {line}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        eprint!("{line}");
        // Every gas particle got rates (the kernels ran, and over
        // neighbours).
        let gas = line
            .split(" gas (")
            .next()
            .and_then(|s| s.rsplit(' ').next());
        let moved = line
            .split(" gas (")
            .nth(1)
            .and_then(|s| s.split(' ').next());
        assert!(gas.is_some() && gas == moved, "{line}");
        dumps.push(std::fs::read(&dump).unwrap_or_else(|e| panic!("{}: {e}", dump.display())));
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(!dumps[0].is_empty());
    let first_difference = dumps[0].iter().zip(&dumps[1]).position(|(a, b)| a != b);
    assert_eq!(dumps[0].len(), dumps[1].len());
    assert_eq!(
        first_difference, None,
        "the walks disagree from byte {first_difference:?} of the state dump"
    );
}
