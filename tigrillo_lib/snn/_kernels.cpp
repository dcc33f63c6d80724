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

#include <cmath>
#include <cstdint>
#include <vector>

namespace {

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
inline double gauss_rest(int64_t hz, uint64_t key2, uint64_t c, const Zig& zg) {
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
void run_impl(KERNEL_ARGS) {
  const int64_t B = v.size(0), n = v.size(1);
  const int64_t L = raster.size(1), W = raster.size(2);
  const int64_t P = part_lo.size(0) - 1, K = delays.size(0);
  const int64_t G = counts.size(3);
  const int64_t NT = tp22.size(0);
  const int64_t G1 = B * n + 1;
  const bool rec_v = v_rec.numel() > 0, rec_s = s_rec.numel() > 0;

  T* __restrict__ V = v.data_ptr<T>();
  T* __restrict__ IEX = iex.data_ptr<T>();
  T* __restrict__ IIN = iin.data_ptr<T>();
  T* __restrict__ I0 = i0.data_ptr<T>();
  int32_t* __restrict__ R = refr.data_ptr<int32_t>();
  int64_t* RAS = raster.data_ptr<int64_t>();
  T* __restrict__ NC = noise_cur.data_ptr<T>();
  const uint8_t* TY = ntype.data_ptr<uint8_t>();
  const T* P22 = tp22.data_ptr<T>();
  const T* P21E = tp21ex.data_ptr<T>();
  const T* P21I = tp21in.data_ptr<T>();
  const T* P20 = tp20.data_ptr<T>();
  const T* P11E = tp11ex.data_ptr<T>();
  const T* P11I = tp11in.data_ptr<T>();
  const T* IE = tie.data_ptr<T>();
  const T* TH = ttheta.data_ptr<T>();
  const T* VR = tvreset.data_ptr<T>();
  const int32_t* RS = trefsteps.data_ptr<int32_t>();
  const double* SD = tsd.data_ptr<double>();
  const int32_t* GRP = group.data_ptr<int32_t>();
  const int64_t* LO = part_lo.data_ptr<int64_t>();
  const int64_t* PTR = ptr.data_ptr<int64_t>();
  const int32_t* TGT = tgt.data_ptr<int32_t>();
  const T* WT = w.data_ptr<T>();
  const int64_t* DL = delays.data_ptr<int64_t>();
  const T* DCT = dc_tab.data_ptr<T>();
  const int64_t* KEYS = keys.data_ptr<int64_t>();
  int32_t* CNT = counts.data_ptr<int32_t>();
  T* VREC = rec_v ? v_rec.data_ptr<T>() : nullptr;
  uint8_t* SREC = rec_s ? s_rec.data_ptr<uint8_t>() : nullptr;
  const Zig zg{kn.data_ptr<int64_t>(), wn.data_ptr<double>(), fn.data_ptr<double>(), zig_r};

  const int64_t units = B * P;
  const int nt = (int)std::max<int64_t>(1, std::min<int64_t>(n_threads, units));

#pragma omp parallel num_threads(nt)
  {
    const int tid = omp_get_thread_num();
    const int nth = omp_get_num_threads();
    std::vector<T> acc((size_t)(2 * n), T(0));  // interleaved (ex, in) per target
    T* __restrict__ ACC = acc.data();
    for (int64_t s = 0; s < n_steps; ++s) {
      const int64_t t = t0 + s;
      for (int64_t u = tid; u < units; u += nth) {
        const int64_t b = u / P, p = u % P;
        const int64_t lo = LO[p], hi = LO[p + 1];
        if (lo >= hi) continue;
        const int64_t off = b * n;
        // 1. deliver the spikes emitted `delay` steps ago onto this part's neurons
        for (int64_t k = 0; k < K; ++k) {
          const int64_t d = DL[k];
          if (t - d < 0) continue;
          const int64_t* row = RAS + (b * L + (t - d) % L) * W;
          const int64_t* pk = PTR + (p * K + k) * G1 + off;
          for (int64_t wi = 0; wi < W; ++wi) {
            uint64_t bits = (uint64_t)row[wi];
            while (bits) {
              const int64_t j = wi * 64 + __builtin_ctzll(bits);
              bits &= bits - 1;
              const int64_t e = pk[j + 1];
              for (int64_t q = pk[j]; q < e; ++q) {
                const T wq = WT[q];
                ACC[2 * (int64_t)TGT[q] + (wq >= T(0) ? 0 : 1)] += wq;
              }
            }
          }
        }
        // 2. the neurons, in NEST's update order; noise redrawn every `period` steps
        const bool draw = (t % period) == 0;
        const uint64_t key = (uint64_t)KEYS[b];
        const uint64_t key2 = key ^ KEY2_XOR;
        const uint64_t cbase = (uint64_t)(t / period) * (uint64_t)n;
        uint64_t pair = ~0ULL, word = 0;
        int64_t* row_now = RAS + (b * L + t % L) * W;
        for (int64_t wi = lo / 64; wi < (hi + 63) / 64; ++wi) row_now[wi] = 0;
        int32_t* cnt = CNT + ((b * P + p) * n_steps + s) * G;
        const T* dct = DCT + b * NT;
        for (int64_t i = lo; i < hi; ++i) {
          const int64_t x = off + i;
          const int ty = TY[i];
          T vx = V[x];
          if (R[x] == 0)
            vx = vx * P22[ty] + IEX[x] * P21E[ty] + IIN[x] * P21I[ty] + (IE[ty] + I0[x]) * P20[ty];
          else
            R[x] -= 1;
          IEX[x] = IEX[x] * P11E[ty] + ACC[2 * i];
          IIN[x] = IIN[x] * P11I[ty] + ACC[2 * i + 1];
          ACC[2 * i] = T(0);
          ACC[2 * i + 1] = T(0);
          const bool spk = vx >= TH[ty];
          if (spk) {
            vx = VR[ty];
            R[x] = RS[ty];
            row_now[i >> 6] |= (int64_t)(1ULL << (i & 63));
            if (GRP[i] >= 0) cnt[GRP[i]] += 1;
          }
          V[x] = vx;
          T nc;
          if (draw && SD[ty] > 0.0) {
            const uint64_t c = cbase + (uint64_t)i;
            if ((c >> 1) != pair) {
              pair = c >> 1;
              word = mix64(key + pair * GOLDEN);
            }
            const int64_t hz = (int64_t)(int32_t)(uint32_t)((c & 1) ? word : (word >> 32));
            nc = (T)(SD[ty] * gauss_rest(hz, key2, c, zg));
            NC[x] = nc;
          } else {
            nc = NC[x];
          }
          I0[x] = dct[ty] + nc;
          if (rec_v) VREC[(b * n_steps + s) * n + i] = vx;
          if (rec_s) SREC[(b * n_steps + s) * n + i] = spk ? 1 : 0;
        }
      }
#pragma omp barrier
    }
  }
}

}  // namespace

void run_window(KERNEL_ARGS) {
  if (v.scalar_type() == torch::kFloat64) {
    run_impl<double>(KERNEL_PASS);
  } else {
    TORCH_CHECK(v.scalar_type() == torch::kFloat32, "run_window: float64 or float32 only");
    run_impl<float>(KERNEL_PASS);
  }
}

PYBIND11_MODULE(TORCH_EXTENSION_NAME, m) {
  m.def("run_window", &run_window, "advance a batch of reservoir networks by n_steps (in place)");
}
