// Fused window of the spiking reservoir: iaf_psc_exp (NEST order), event-driven delivery
// from a bit-packed spike history, counter-based ziggurat noise. Mirrors
// tigrillo_lib/snn/reservoir.py::_run_torch operation by operation (same bits).
//
// Work unit = (network b, target part p): part p owns neurons [lo_p, hi_p) of every network
// (boundaries multiples of 64), updates them, and delivers the synapses onto them. Units are
// spread over OpenMP threads with one barrier per step, so the result does not depend on
// the number of threads.
#include <torch/extension.h>
#include <omp.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <thread>
#include <vector>

namespace {

// Step barrier that spins briefly, then yields: on a shared (oversubscribed) machine a
// descheduled partner thread must not be waited for by burning the only free core.
struct YieldBarrier {
  std::atomic<int> count{0};
  std::atomic<int> gen{0};
  int n;
  explicit YieldBarrier(int n_) : n(n_) {}
  void wait() {
    const int g = gen.load(std::memory_order_acquire);
    if (count.fetch_add(1, std::memory_order_acq_rel) == n - 1) {
      count.store(0, std::memory_order_relaxed);
      gen.fetch_add(1, std::memory_order_release);
      return;
    }
    int spins = 0;
    while (gen.load(std::memory_order_acquire) == g) {
      if (++spins > 64) std::this_thread::yield();
    }
  }
};

constexpr uint64_t GOLDEN = 0x9E3779B97F4A7C15ULL;
constexpr uint64_t STRIDE = 256;
constexpr double TWO_M32 = 2.3283064365386963e-10;

inline uint64_t mix64(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

struct Zig {
  const int64_t* kn;
  const double* wn;
  const double* fn;
  double r;
};

constexpr uint64_t KEY2_XOR = 0x5851F42D4C957F2DULL;

inline uint64_t extra(uint64_t key2, uint64_t c, uint64_t a) {
  return mix64(key2 + (c * STRIDE + a) * GOLDEN);
}

// Sample c of stream key, given the first candidate hz (a half of mix64(key + (c>>1) GOLDEN)).
__attribute__((noinline)) double gauss_rest(int64_t hz, uint64_t key2, uint64_t c, const Zig& zg) {
  uint64_t a = 0;
  for (;;) {
    const int64_t iz = hz & 127;
    const int64_t ahz = hz < 0 ? -hz : hz;
    if (ahz < zg.kn[iz]) return (double)hz * zg.wn[iz];
    const uint64_t z = extra(key2, c, a++);
    const double u = (double)(uint32_t)(z & 0xFFFFFFFFULL) * TWO_M32;
    if (iz == 0) {
      for (;;) {
        const uint64_t z2 = extra(key2, c, a++);
        const double u1 = ((double)(uint32_t)(z2 >> 32) + 0.5) * TWO_M32;
        const double u2 = ((double)(uint32_t)(z2 & 0xFFFFFFFFULL) + 0.5) * TWO_M32;
        const double x = -std::log(u1) / zg.r;
        const double y = -std::log(u2);
        if (y + y >= x * x) return hz > 0 ? zg.r + x : -(zg.r + x);
      }
    }
    const double x = (double)hz * zg.wn[iz];
    if (zg.fn[iz] + u * (zg.fn[iz - 1] - zg.fn[iz]) < std::exp(-0.5 * x * x)) return x;
    hz = (int64_t)(int32_t)(uint32_t)(extra(key2, c, a++) >> 32);
  }
}

#define KERNEL_ARGS                                                                           \
  torch::Tensor v, torch::Tensor iex, torch::Tensor iin, torch::Tensor i0, torch::Tensor refr,  \
      torch::Tensor raster, torch::Tensor noise_cur, torch::Tensor ntype, torch::Tensor tp22,   \
      torch::Tensor tp21ex, torch::Tensor tp21in, torch::Tensor tp20, torch::Tensor tp11ex,     \
      torch::Tensor tp11in, torch::Tensor tie, torch::Tensor ttheta, torch::Tensor tvreset,     \
      torch::Tensor trefsteps, torch::Tensor tsd, torch::Tensor group, torch::Tensor part_lo,   \
      torch::Tensor ptr, torch::Tensor tgt, torch::Tensor w, torch::Tensor delays,              \
      torch::Tensor dc_tab, torch::Tensor keys, torch::Tensor kn, torch::Tensor wn,             \
      torch::Tensor fn, double zig_r, int64_t t0, int64_t n_steps, int64_t period,              \
      torch::Tensor counts, torch::Tensor v_rec, torch::Tensor s_rec, int64_t n_threads

#define KERNEL_PASS                                                                           \
  v, iex, iin, i0, refr, raster, noise_cur, ntype, tp22, tp21ex, tp21in, tp20, tp11ex, tp11in, \
      tie, ttheta, tvreset, trefsteps, tsd, group, part_lo, ptr, tgt, w, delays, dc_tab, keys,  \
      kn, wn, fn, zig_r, t0, n_steps, period, counts, v_rec, s_rec, n_threads

template <typename T>
struct Ctx {
  int64_t B, n, L, W, P, K, G, NT, G1, n_steps, t0, period;
  bool rec_v, rec_s;
  T *V, *IEX, *IIN, *I0, *NC;
  int32_t* R;
  int64_t* RAS;
  const uint8_t* TY;
  const T *P22, *P21E, *P21I, *P20, *P11E, *P11I, *IE, *TH, *VR;
  const int32_t* RS;
  const double* SD;
  const int32_t* GRP;
  const int64_t* LO;
  const int64_t* SEG;  // [n_seg + 1] starts of runs of one neuron type (multiples of nothing)
  int64_t n_seg;
  const int64_t* PTR;
  const int32_t* TGT;  // target slot: neuron index, + n for inhibitory (negative) weights
  const T* WT;
  const int64_t* DL;
  const T* DCT;
  const int64_t* KEYS;
  int32_t* CNT;
  T* VREC;
  uint8_t* SREC;
  Zig zg;
  int64_t* REFI;  // scratch per thread (set in unit_step's caller)
  void* REFV;
};

// One step of one unit (network b, part p): noise, neuron update, delivery, spike detection.
template <typename T>
__attribute__((noinline)) void unit_step(const Ctx<T>& c0, int64_t b, int64_t p, int64_t s,
                                         int64_t* refi, T* refv) {
  Ctx<T> c = c0;
  c.REFI = refi;
  c.REFV = refv;
  const int64_t n = c.n, t = c.t0 + s;
  const int64_t lo = c.LO[p], hi = c.LO[p + 1];
  if (lo >= hi) return;
  const int64_t off = b * n;
  T* __restrict__ V = c.V + off;
  T* __restrict__ IEX = c.IEX + off;
  T* __restrict__ IIN = c.IIN + off;
  T* __restrict__ I0 = c.I0 + off;
  T* __restrict__ NC = c.NC + off;
  int32_t* __restrict__ R = c.R + off;
  // 2. noise redrawn every `period` steps (two samples per hash word)
  if (t % c.period == 0) {
    const uint64_t key = (uint64_t)c.KEYS[b];
    const uint64_t key2 = key ^ KEY2_XOR;
    const uint64_t cbase = (uint64_t)(t / c.period) * (uint64_t)n;
    uint64_t pair = ~0ULL, word = 0;
    const int64_t* __restrict__ kn = c.zg.kn;
    const double* __restrict__ wn = c.zg.wn;
    for (int64_t g = 0; g < c.n_seg; ++g) {
      const int64_t a0 = std::max(lo, c.SEG[g]), a1 = std::min(hi, c.SEG[g + 1]);
      if (a0 >= a1) continue;
      const double sd = c.SD[c.TY[a0]];
      if (!(sd > 0.0)) continue;
      for (int64_t i = a0; i < a1; ++i) {
        const uint64_t cc = cbase + (uint64_t)i;
        if ((cc >> 1) != pair) {
          pair = cc >> 1;
          word = mix64(key + pair * GOLDEN);
        }
        const int64_t hz = (int64_t)(int32_t)(uint32_t)((cc & 1) ? word : (word >> 32));
        const int64_t iz = hz & 127;
        const int64_t ahz = hz < 0 ? -hz : hz;
        const double g = ahz < kn[iz] ? (double)hz * wn[iz] : gauss_rest(hz, key2, cc, c.zg);
        NC[i] = (T)(sd * g);
      }
    }
  }
  // 3. the neurons, in NEST's update order, run by run of one type (constants in registers)
  const T* dct = c.DCT + b * c.NT;
  int64_t* row_now = c.RAS + (b * c.L + t % c.L) * c.W;
  for (int64_t wi = lo / 64; wi < (hi + 63) / 64; ++wi) row_now[wi] = 0;
  int32_t* cnt = c.CNT + ((b * c.P + p) * c.n_steps + s) * c.G;
  // refractory neurons keep V and count down; remember their V (rare) ...
  int64_t n_ref = 0;
  int64_t* __restrict__ ref_idx = c.REFI;
  T* __restrict__ ref_v = (T*)c.REFV;
  for (int64_t i = lo; i < hi; ++i) {
    const int32_t r = R[i];
    if (r != 0) {
      R[i] = r - 1;
      ref_idx[n_ref] = i;
      ref_v[n_ref++] = V[i];
    }
  }
  // ... update everyone (a straight, vectorisable loop per run of one type) ...
  for (int64_t g = 0; g < c.n_seg; ++g) {
    const int64_t a0 = std::max(lo, c.SEG[g]), a1 = std::min(hi, c.SEG[g + 1]);
    if (a0 >= a1) continue;
    const int ty = c.TY[a0];
    const T p22 = c.P22[ty], p21e = c.P21E[ty], p21i = c.P21I[ty], p20 = c.P20[ty];
    const T p11e = c.P11E[ty], p11i = c.P11I[ty], ie = c.IE[ty], dc = dct[ty];
#pragma omp simd
    for (int64_t i = a0; i < a1; ++i) {
      V[i] = V[i] * p22 + IEX[i] * p21e + IIN[i] * p21i + (ie + I0[i]) * p20;
      IEX[i] = IEX[i] * p11e;
      IIN[i] = IIN[i] * p11i;
      I0[i] = dc + NC[i];
    }
  }
  // ... and put the refractory ones back
  for (int64_t q = 0; q < n_ref; ++q) V[ref_idx[q]] = ref_v[q];
  // deliver the spikes emitted `delay` steps ago onto this part's (decayed) currents; they
  // act on V from the next step. Slot >= n: inhibitory channel.
  for (int64_t k = 0; k < c.K; ++k) {
    const int64_t d = c.DL[k];
    if (t - d < 0) continue;
    const int64_t* row = c.RAS + (b * c.L + (t - d) % c.L) * c.W;
    const int64_t* pk = c.PTR + (p * c.K + k) * c.G1 + off;
    const int32_t* __restrict__ TGT = c.TGT;
    const T* __restrict__ WT = c.WT;
    for (int64_t wi = 0; wi < c.W; ++wi) {
      uint64_t bits = (uint64_t)row[wi];
      while (bits) {
        const int64_t j = wi * 64 + __builtin_ctzll(bits);
        bits &= bits - 1;
        const int64_t e = pk[j + 1];
        for (int64_t q = pk[j]; q < e; ++q) {
          const int64_t slot = TGT[q];
          T* dst = slot < n ? IEX + slot : IIN + (slot - n);
          *dst += WT[q];
        }
      }
    }
  }
  // spikes
  for (int64_t g = 0; g < c.n_seg; ++g) {
    const int64_t a0 = std::max(lo, c.SEG[g]), a1 = std::min(hi, c.SEG[g + 1]);
    if (a0 >= a1) continue;
    const int ty = c.TY[a0];
    const T th = c.TH[ty], vr = c.VR[ty];
    const int32_t rs = c.RS[ty];
    for (int64_t i = a0; i < a1; ++i) {
      if (V[i] >= th) {
        V[i] = vr;
        R[i] = rs;
        row_now[i >> 6] |= (int64_t)(1ULL << (i & 63));
        if (c.GRP[i] >= 0) cnt[c.GRP[i]] += 1;
      }
    }
  }
  if (c.rec_v)
    for (int64_t i = lo; i < hi; ++i) c.VREC[(b * c.n_steps + s) * n + i] = V[i];
  if (c.rec_s)
    for (int64_t i = lo; i < hi; ++i)
      c.SREC[(b * c.n_steps + s) * n + i] = (uint8_t)(((uint64_t)row_now[i >> 6] >> (i & 63)) & 1);
}

template <typename T>
void run_impl(KERNEL_ARGS, torch::Tensor seg) {
  Ctx<T> c;
  c.B = v.size(0);
  c.n = v.size(1);
  c.L = raster.size(1);
  c.W = raster.size(2);
  c.P = part_lo.size(0) - 1;
  c.K = delays.size(0);
  c.G = counts.size(3);
  c.NT = tp22.size(0);
  c.G1 = c.B * c.n + 1;
  c.n_steps = n_steps;
  c.t0 = t0;
  c.period = period;
  c.rec_v = v_rec.numel() > 0;
  c.rec_s = s_rec.numel() > 0;
  c.V = v.data_ptr<T>();
  c.IEX = iex.data_ptr<T>();
  c.IIN = iin.data_ptr<T>();
  c.I0 = i0.data_ptr<T>();
  c.NC = noise_cur.data_ptr<T>();
  c.R = refr.data_ptr<int32_t>();
  c.RAS = raster.data_ptr<int64_t>();
  c.TY = ntype.data_ptr<uint8_t>();
  c.P22 = tp22.data_ptr<T>();
  c.P21E = tp21ex.data_ptr<T>();
  c.P21I = tp21in.data_ptr<T>();
  c.P20 = tp20.data_ptr<T>();
  c.P11E = tp11ex.data_ptr<T>();
  c.P11I = tp11in.data_ptr<T>();
  c.IE = tie.data_ptr<T>();
  c.TH = ttheta.data_ptr<T>();
  c.VR = tvreset.data_ptr<T>();
  c.RS = trefsteps.data_ptr<int32_t>();
  c.SD = tsd.data_ptr<double>();
  c.GRP = group.data_ptr<int32_t>();
  c.LO = part_lo.data_ptr<int64_t>();
  c.SEG = seg.data_ptr<int64_t>();
  c.n_seg = seg.size(0) - 1;
  c.PTR = ptr.data_ptr<int64_t>();
  c.TGT = tgt.data_ptr<int32_t>();
  c.WT = w.data_ptr<T>();
  c.DL = delays.data_ptr<int64_t>();
  c.DCT = dc_tab.data_ptr<T>();
  c.KEYS = keys.data_ptr<int64_t>();
  c.CNT = counts.data_ptr<int32_t>();
  c.VREC = c.rec_v ? v_rec.data_ptr<T>() : nullptr;
  c.SREC = c.rec_s ? s_rec.data_ptr<uint8_t>() : nullptr;
  c.zg = Zig{kn.data_ptr<int64_t>(), wn.data_ptr<double>(), fn.data_ptr<double>(), zig_r};

  const int64_t units = c.B * c.P;
  const int nt = (int)std::max<int64_t>(1, std::min<int64_t>(n_threads, units));
  const int64_t n = c.n;
  if (c.P == 1) {
    // whole networks are independent: no barrier, each thread runs its networks to the end
#pragma omp parallel for num_threads(nt) schedule(static)
    for (int64_t b = 0; b < c.B; ++b) {
      std::vector<T> refv((size_t)n);
      std::vector<int64_t> refi((size_t)n);
      for (int64_t s = 0; s < n_steps; ++s)
        unit_step<T>(c, b, 0, s, refi.data(), refv.data());
    }
    return;
  }
  YieldBarrier bar(nt);
#pragma omp parallel num_threads(nt)
  {
    const int tid = omp_get_thread_num();
    const int nth = omp_get_num_threads();
#pragma omp single
    bar.n = nth;  // the team may be smaller than asked; implicit barrier after `single`
    std::vector<T> refv((size_t)n);
    std::vector<int64_t> refi((size_t)n);
    for (int64_t s = 0; s < n_steps; ++s) {
      for (int64_t u = tid; u < units; u += nth)
        unit_step<T>(c, u / c.P, u % c.P, s, refi.data(), refv.data());
      bar.wait();
    }
  }
}

}  // namespace

void run_window(KERNEL_ARGS, torch::Tensor seg) {
  if (v.scalar_type() == torch::kFloat64) {
    run_impl<double>(KERNEL_PASS, seg);
  } else {
    TORCH_CHECK(v.scalar_type() == torch::kFloat32, "run_window: float64 or float32 only");
    run_impl<float>(KERNEL_PASS, seg);
  }
}

PYBIND11_MODULE(TORCH_EXTENSION_NAME, m) {
  // The GIL is released: the closed loop steps the bodies on another thread meanwhile.
  m.def("run_window", &run_window, "advance a batch of reservoir networks by n_steps (in place)",
        py::call_guard<py::gil_scoped_release>());
}
