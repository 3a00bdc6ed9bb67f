// Host run of the tracers' stages as CudaBackend launches them
// (kernels/tracers.cu compiled as plain C++), for tests/host_tracers.rs.
// Like stages.cpp it knows no layout of its own: the input holds what the
// backend would hand the kernels, made by the crate's Rust code
// (params.rs's Grid, Phys and P, src/tracers.rs's TrRelease and TrStep,
// the launch geometry).
//
// Input (argv[1], little-endian):
//   u32 n, n_cell_start, has_h, n_tracers, n_releases, blocks, threads;
//   Grid; Phys; P (32 byte offsets into the arrays); u64 array bytes;
//   the arrays; the cell starts;
//   TrRelease[n_releases]; TrStep; f32 predict_dt;
//   the tracers: 10 f32 arrays of n_tracers (x y z, start, slope, age),
//   u16 release[n_tracers], u8 status[n_tracers].
// Output: argv[2].sample, the tracer arrays (same layout) after tr_sample;
// argv[2].predict, after tr_predict of predict_dt on top of it.
#include "cuda_shim.h"

#include "../../kernels/tracers.cu"

#include <string>

static_assert(sizeof(Grid) == 64 && sizeof(Phys) == 200 && sizeof(P) == 32 * 8, "params.rs layouts");
static_assert(sizeof(TrRelease) == 72 && sizeof(TrState) == 12 * 8 && sizeof(TrStep) == 32,
              "tracers.rs layouts");

struct Input {
    u32 n, n_cell_start, has_h, n_tracers, n_releases, blocks, threads;
    Grid g;
    Phys ph;
    P p;
    std::vector<u64> arrays;
    std::vector<u32> cell_start;
    std::vector<TrRelease> rel;
    TrStep step;
    float predict_dt;
    std::vector<float> f[10];
    std::vector<u16> release;
    std::vector<u8> status;
};

static bool read_input(const char* path, Input& in) {
    FILE* f = fopen(path, "rb");
    if (!f) { perror(path); return false; }
    u64 offsets[32], bytes = 0;
    bool ok = fread(&in.n, 4, 7, f) == 7 && fread(&in.g, sizeof in.g, 1, f) == 1 &&
              fread(&in.ph, sizeof in.ph, 1, f) == 1 && fread(offsets, 8, 32, f) == 32 &&
              fread(&bytes, 8, 1, f) == 1;
    if (ok) {
        in.arrays.assign((bytes + 7) / 8, 0);
        in.cell_start.resize(in.n_cell_start);
        in.rel.resize(in.n_releases);
        ok = fread(in.arrays.data(), 1, bytes, f) == bytes &&
             fread(in.cell_start.data(), 4, in.n_cell_start, f) == in.n_cell_start &&
             fread(in.rel.data(), sizeof(TrRelease), in.n_releases, f) == in.n_releases &&
             fread(&in.step, sizeof in.step, 1, f) == 1 && fread(&in.predict_dt, 4, 1, f) == 1;
    }
    const size_t m = in.n_tracers;
    for (int k = 0; ok && k < 10; ++k) {
        in.f[k].resize(m);
        ok = fread(in.f[k].data(), 4, m, f) == m;
    }
    in.release.resize(m);
    in.status.resize(m);
    ok = ok && fread(in.release.data(), 2, m, f) == m && fread(in.status.data(), 1, m, f) == m;
    fclose(f);
    if (!ok) { fprintf(stderr, "%s: short input\n", path); return false; }
    for (u64& o : offsets) o += (u64)(uintptr_t)in.arrays.data();
    memcpy(&in.p, offsets, sizeof in.p);
    if (!in.has_h) in.p.h = nullptr;
    return true;
}

static TrState tracer_state(Input& in) {
    auto* f = in.f;
    return TrState{f[0].data(), f[1].data(), f[2].data(), f[3].data(), f[4].data(), f[5].data(),
                   f[6].data(), f[7].data(), f[8].data(), f[9].data(), in.release.data(), in.status.data()};
}

static bool dump(const std::string& path, const Input& in) {
    FILE* f = fopen(path.c_str(), "wb");
    if (!f) { perror(path.c_str()); return false; }
    const size_t m = in.n_tracers;
    bool ok = true;
    for (int k = 0; k < 10; ++k) ok = ok && fwrite(in.f[k].data(), 4, m, f) == m;
    ok = ok && fwrite(in.release.data(), 2, m, f) == m && fwrite(in.status.data(), 1, m, f) == m;
    return fclose(f) == 0 && ok;
}

int main(int argc, char** argv) {
    if (argc != 3) { fprintf(stderr, "usage: tracers INPUT OUT_PREFIX\n"); return 2; }
    Input in;
    if (!read_input(argv[1], in)) return 2;
    const int m = (int)in.n_tracers;
    const std::string out = argv[2];
    TrState t = tracer_state(in);
    // CudaBackend::tracers_sample
    // Any permutation gives the same results: reversed, to show it.
    std::vector<u32> order(m);
    for (int k = 0; k < m; ++k) order[k] = (u32)(m - 1 - k);
    launch((int)in.blocks, (int)in.threads, [&] {
        tr_sample(m, t, in.rel.data(), in.step, in.p, in.g, in.ph, in.cell_start.data(), order.data());
    });
    if (!dump(out + ".sample", in)) return 2;
    // CudaBackend::tracers_predict
    launch((int)in.blocks, (int)in.threads, [&] { tr_predict(m, t, in.rel.data(), in.step.seed, in.predict_dt); });
    if (!dump(out + ".predict", in)) return 2;
    return 0;
}
