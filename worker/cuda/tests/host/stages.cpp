// Host run of DC, HFC and US as CudaBackend launches them (kernels/dc.cu,
// hfc.cu, us.cu and diag.cu compiled as plain C++), for
// tests/host_parity.rs. Knows no layout of its own: the input file holds
// what the backend would hand the kernels, made by the crate's Rust code
// (params.rs's Grid and Phys, state.rs's P and device arrays, the launch
// geometry); this program runs the launches in the backend's order and
// writes the device arrays after each stage.
//
// Input (argv[1], little-endian):
//   u32 n, n_cell_start, has_h, closing; f64 dt_max, dt_cap;
//   u32 launch[6][2] (blocks, threads of dc_eos, dc_walls, hfc_rates,
//   us_close_reduce, diag_finalize, us_open);
//   Grid; Phys; P (32 byte offsets into the arrays); u64 array bytes;
//   the arrays (the f32 buffers, h if has_h, kind, flags); the cell starts;
//   then u32 n_points, f32 points[3 n_points] (the statistics' points).
// Output (argv[2].dc, .hfc, .us): the arrays, then DiagResult; .stats: the
// statistics' f64 words after two samples of the state after HFC
// (CudaBackend::stats_sample, kernels/stats.cu).
//   Fans (fan_apply after hfc_rates when n > 0); u32 n_sinks, then per
//   aspirator SinkBox and u32 count.
// Output (argv[2].dc, .hfc, .us): the arrays, then DiagResult; with
// aspirators also .sink: sink_take run on a copy of the input, the arrays,
// then the SinkTotal of each.
#include "cuda_shim.h"

#include "../../kernels/dc.cu"
#include "../../kernels/hfc.cu"
#include "../../kernels/us.cu"
#include "../../kernels/diag.cu"
#include "../../kernels/stats.cu"
#include "../../kernels/devices.cu"

#include <chrono>
#include <string>

static_assert(sizeof(Grid) == 64 && sizeof(Phys) == 200 && sizeof(P) == 32 * 8, "params.rs layouts");
static_assert(sizeof(FanBox) == 40 && sizeof(Fans) == MAX_FANS * 40 + 8 && sizeof(SinkBox) == 24 &&
                  sizeof(SinkTotal) == 16,
              "devices.rs layouts");

struct Input {
    u32 n, n_cell_start, has_h, closing;
    double dt_max, dt_cap;
    u32 launch[6][2];
    Grid g;
    Phys ph;
    P p;
    std::vector<u64> arrays;    // 8-byte words: any array's start is aligned
    std::vector<u32> cell_start;
    std::vector<float> points;  // x y z per statistics point
    Fans fans;
    std::vector<SinkBox> sinks;
    std::vector<u32> sink_counts;
};

static bool read_input(const char* path, Input& in) {
    FILE* f = fopen(path, "rb");
    if (!f) { perror(path); return false; }
    u64 offsets[32], bytes = 0;
    bool ok = fread(&in.n, 4, 4, f) == 4 && fread(&in.dt_max, 8, 2, f) == 2 &&
              fread(in.launch, 4, 12, f) == 12 && fread(&in.g, sizeof in.g, 1, f) == 1 &&
              fread(&in.ph, sizeof in.ph, 1, f) == 1 && fread(offsets, 8, 32, f) == 32 &&
              fread(&bytes, 8, 1, f) == 1;
    if (ok) {
        in.arrays.assign((bytes + 7) / 8, 0);
        in.cell_start.resize(in.n_cell_start);
        ok = fread(in.arrays.data(), 1, bytes, f) == bytes &&
             fread(in.cell_start.data(), 4, in.n_cell_start, f) == in.n_cell_start;
    }
    u32 n_points = 0;
    if (ok) ok = fread(&n_points, 4, 1, f) == 1;
    if (ok) {
        in.points.resize(3 * (size_t)n_points);
        ok = fread(in.points.data(), 4, in.points.size(), f) == in.points.size();
    }
    u32 n_sinks = 0;
    ok = ok && fread(&in.fans, sizeof in.fans, 1, f) == 1 && fread(&n_sinks, 4, 1, f) == 1;
    for (u32 k = 0; ok && k < n_sinks; ++k) {
        SinkBox b;
        u32 c = 0;
        ok = fread(&b, sizeof b, 1, f) == 1 && fread(&c, 4, 1, f) == 1;
        in.sinks.push_back(b);
        in.sink_counts.push_back(c);
    }
    fclose(f);
    if (!ok) { fprintf(stderr, "%s: short input\n", path); return false; }
    // The offsets become this process's addresses.
    for (u64& o : offsets) o += (u64)(uintptr_t)in.arrays.data();
    memcpy(&in.p, offsets, sizeof in.p);
    if (!in.has_h) in.p.h = nullptr;
    return true;
}

static bool dump(const std::string& path, const Input& in, const DiagResult& res) {
    FILE* f = fopen(path.c_str(), "wb");
    if (!f) { perror(path.c_str()); return false; }
    bool ok = fwrite(in.arrays.data(), 8, in.arrays.size(), f) == in.arrays.size() &&
              fwrite(&res, sizeof res, 1, f) == 1;
    return fclose(f) == 0 && ok;
}

int main(int argc, char** argv) {
    if (argc != 3) { fprintf(stderr, "usage: stages INPUT OUT_PREFIX\n"); return 2; }
    Input in;
    if (!read_input(argv[1], in)) return 2;
    const int n = (int)in.n;
    const u32* cs = in.cell_start.data();
    P& p = in.p;
    auto run = [&](int k, auto kernel) { launch((int)in.launch[k][0], (int)in.launch[k][1], kernel); };
    DiagResult res;
    memset(&res, 0, sizeof res);
    std::vector<Partial> partials(RED_BLOCKS);
    const std::string out = argv[2];

    // Seconds each stage took (the emulated warps' barriers dominate).
    auto t0 = std::chrono::steady_clock::now();
    double took[3];
    auto lap = [&](int k) {
        auto t = std::chrono::steady_clock::now();
        took[k] = std::chrono::duration<double>(t - t0).count();
        t0 = t;
    };
    // CudaBackend::sink, on a copy (the stages below start from the input).
    if (!in.sinks.empty()) {
        Input copy = in;
        const u64 shift = (u64)(uintptr_t)copy.arrays.data() - (u64)(uintptr_t)in.arrays.data();
        u64 words[32];
        memcpy(words, &copy.p, sizeof words);
        for (u64& w : words) if (w) w += shift;
        memcpy(&copy.p, words, sizeof words);
        std::vector<SinkTotal> totals(in.sinks.size());
        memset(totals.data(), 0, totals.size() * sizeof(SinkTotal));
        for (size_t k = 0; k < in.sinks.size(); ++k) {
            if (in.sink_counts[k] == 0) continue;
            launch(1, SINK_THREADS, [&] { sink_take(n, copy.p, in.sinks[k], in.sink_counts[k], &totals[k]); });
        }
        FILE* f = fopen((out + ".sink").c_str(), "wb");
        if (!f) { perror("sink"); return 2; }
        bool ok = fwrite(copy.arrays.data(), 8, copy.arrays.size(), f) == copy.arrays.size() &&
                  fwrite(totals.data(), sizeof(SinkTotal), totals.size(), f) == totals.size();
        if (fclose(f) != 0 || !ok) return 2;
    }
    // CudaBackend::dc
    run(0, [&] { dc_eos(n, p, in.g, in.ph, cs); });
    run(1, [&] { dc_walls(n, p, in.g, in.ph, cs); });
    lap(0);
    if (!dump(out + ".dc", in, res)) return 2;
    // CudaBackend::hfc
    run(2, [&] { hfc_rates(n, p, in.g, in.ph, cs); });
    if (in.fans.n > 0) run(0, [&] { fan_apply(n, p, in.fans); });
    lap(1);
    if (!dump(out + ".hfc", in, res)) return 2;
    // CudaBackend::stats_sample, twice (the second adds to the first's sums).
    {
        const int np = (int)(in.points.size() / 3);
        std::vector<double> sums((size_t)STATS_WORDS * np, 0.0);
        for (int k = 0; k < 2; ++k)
            launch((np + 255) / 256, 256, [&] { stats_accumulate(np, p, in.g, in.ph, cs, in.points.data(), sums.data()); });
        FILE* f = fopen((out + ".stats").c_str(), "wb");
        if (!f) { perror("stats"); return 2; }
        bool ok = fwrite(sums.data(), 8, sums.size(), f) == sums.size();
        if (fclose(f) != 0 || !ok) return 2;
    }
    // CudaBackend::us
    const int closing = (int)in.closing, blocks = (int)in.launch[3][0];
    run(3, [&] { us_close_reduce(n, p, in.ph, closing, &res, partials.data()); });
    run(4, [&] { diag_finalize(blocks, partials.data(), in.dt_max, in.dt_cap, &res); });
    run(5, [&] { us_open(n, p, in.ph, &res); });
    lap(2);
    if (!dump(out + ".us", in, res)) return 2;
    printf("dc %.1f s, hfc %.1f s, us %.1f s", took[0], took[1], took[2]);
    return 0;
}
