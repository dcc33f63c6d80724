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

inline double gauss(uint64_t key, uint64_t c, const Zig& zg) {
  uint64_t a = 0;
  for (;;) {
    const uint64_t z = mix64(key + (c * STRIDE + a) * GOLDEN);
    ++a;
    const int64_t hz = (int64_t)(int32_t)(uint32_t)(z >> 32);
    const int64_t iz = hz & 127;
    const int64_t ahz = hz < 0 ? -hz : hz;
    if (ahz < zg.kn[iz]) return (double)hz * zg.wn[iz];
    const double u = (double)(uint32_t)(z & 0xFFFFFFFFULL) * TWO_M32;
    if (iz == 0) {
      for (;;) {
        const uint64_t z2 = mix64(key + (c * STRIDE + a) * GOLDEN);
        ++a;
        const double u1 = ((double)(uint32_t)(z2 >> 32) + 0.5) * TWO_M32;
        const double u2 = ((double)(uint32_t)(z2 & 0xFFFFFFFFULL) + 0.5) * TWO_M32;
        const double x = -std::log(u1) / zg.r;
        const double y = -std::log(u2);
        if (y + y >= x * x) return hz > 0 ? zg.r + x : -(zg.r + x);
      }
    }
    const double x = (double)hz * zg.wn[iz];
    if (zg.fn[iz] + u * (zg.fn[iz - 1] - zg.fn[iz]) < std::exp(-0.5 * x * x)) return x;
  }
}

template <typename T>
void run_impl(torch::Tensor v, torch::Tensor iex, torch::Tensor iin, torch::Tensor i0,
              torch::Tensor refr, torch::Tensor raster, torch::Tensor noise_cur,
              torch::Tensor p22, torch::Tensor p21ex, torch::Tensor p21in, torch::Tensor p20,
              torch::Tensor p11ex, torch::Tensor p11in, torch::Tensor ie, torch::Tensor theta,
              torch::Tensor vreset, torch::Tensor refsteps, torch::Tensor noise_sd,
              torch::Tensor group, torch::Tensor part_lo, torch::Tensor ptr, torch::Tensor tgt,
              torch::Tensor w, torch::Tensor delays, torch::Tensor dc, torch::Tensor keys,
              torch::Tensor kn, torch::Tensor wn, torch::Tensor fn, double zig_r, int64_t t0,
              int64_t n_steps, int64_t period, torch::Tensor counts, torch::Tensor v_rec,
              torch::Tensor s_rec, int64_t n_threads) {
  const int64_t B = v.size(0), n = v.size(1);
  const int64_t L = raster.size(1), W = raster.size(2);
  const int64_t P = part_lo.size(0) - 1, K = delays.size(0);
  const int64_t G = counts.size(3);
  const int64_t G1 = B * n + 1;
  const bool rec_v = v_rec.numel() > 0, rec_s = s_rec.numel() > 0;

  T* V = v.data_ptr<T>();
  T* IEX = iex.data_ptr<T>();
  T* IIN = iin.data_ptr<T>();
  T* I0 = i0.data_ptr<T>();
  int32_t* R = refr.data_ptr<int32_t>();
  int64_t* RAS = raster.data_ptr<int64_t>();
  T* NC = noise_cur.data_ptr<T>();
  const T* P22 = p22.data_ptr<T>();
  const T* P21E = p21ex.data_ptr<T>();
  const T* P21I = p21in.data_ptr<T>();
  const T* P20 = p20.data_ptr<T>();
  const T* P11E = p11ex.data_ptr<T>();
  const T* P11I = p11in.data_ptr<T>();
  const T* IE = ie.data_ptr<T>();
  const T* TH = theta.data_ptr<T>();
  const T* VR = vreset.data_ptr<T>();
  const int32_t* RS = refsteps.data_ptr<int32_t>();
  const double* SD = noise_sd.data_ptr<double>();
  const int32_t* GRP = group.data_ptr<int32_t>();
  const int64_t* LO = part_lo.data_ptr<int64_t>();
  const int64_t* PTR = ptr.data_ptr<int64_t>();
  const int32_t* TGT = tgt.data_ptr<int32_t>();
  const T* WT = w.data_ptr<T>();
  const int64_t* DL = delays.data_ptr<int64_t>();
  const T* DC = dc.data_ptr<T>();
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
    std::vector<T> acc_ex(n, T(0)), acc_in(n, T(0));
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
                if (wq >= T(0))
                  acc_ex[TGT[q]] += wq;
                else
                  acc_in[TGT[q]] += wq;
              }
            }
          }
        }
        // 2. noise redrawn every `period` steps
        if (t % period == 0) {
          const uint64_t key = (uint64_t)KEYS[b];
          const uint64_t cbase = (uint64_t)(t / period) * (uint64_t)n;
          for (int64_t i = lo; i < hi; ++i)
            if (SD[i] > 0.0) NC[off + i] = (T)(SD[i] * gauss(key, cbase + (uint64_t)i, zg));
        }
        // 3. the neurons, in NEST's update order
        int64_t* row_now = RAS + (b * L + t % L) * W;
        for (int64_t wi = lo / 64; wi < (hi + 63) / 64; ++wi) row_now[wi] = 0;
        int32_t* cnt = CNT + ((b * P + p) * n_steps + s) * G;
        for (int64_t i = lo; i < hi; ++i) {
          const int64_t x = off + i;
          T vx = V[x];
          if (R[x] == 0)
            vx = vx * P22[i] + IEX[x] * P21E[i] + IIN[x] * P21I[i] + (IE[i] + I0[x]) * P20[i];
          else
            R[x] -= 1;
          IEX[x] = IEX[x] * P11E[i] + acc_ex[i];
          IIN[x] = IIN[x] * P11I[i] + acc_in[i];
          acc_ex[i] = T(0);
          acc_in[i] = T(0);
          const bool spk = vx >= TH[i];
          if (spk) {
            vx = VR[i];
            R[x] = RS[i];
            row_now[i >> 6] |= (int64_t)(1ULL << (i & 63));
            if (GRP[i] >= 0) cnt[GRP[i]] += 1;
          }
          V[x] = vx;
          I0[x] = DC[x] + NC[x];
          if (rec_v) VREC[(b * n_steps + s) * n + i] = vx;
          if (rec_s) SREC[(b * n_steps + s) * n + i] = spk ? 1 : 0;
        }
      }
#pragma omp barrier
    }
  }
}

}  // namespace

void run_window(torch::Tensor v, torch::Tensor iex, torch::Tensor iin, torch::Tensor i0,
                torch::Tensor refr, torch::Tensor raster, torch::Tensor noise_cur,
                torch::Tensor p22, torch::Tensor p21ex, torch::Tensor p21in, torch::Tensor p20,
                torch::Tensor p11ex, torch::Tensor p11in, torch::Tensor ie, torch::Tensor theta,
                torch::Tensor vreset, torch::Tensor refsteps, torch::Tensor noise_sd,
                torch::Tensor group, torch::Tensor part_lo, torch::Tensor ptr, torch::Tensor tgt,
                torch::Tensor w, torch::Tensor delays, torch::Tensor dc, torch::Tensor keys,
                torch::Tensor kn, torch::Tensor wn, torch::Tensor fn, double zig_r, int64_t t0,
                int64_t n_steps, int64_t period, torch::Tensor counts, torch::Tensor v_rec,
                torch::Tensor s_rec, int64_t n_threads) {
  if (v.scalar_type() == torch::kFloat64) {
    run_impl<double>(v, iex, iin, i0, refr, raster, noise_cur, p22, p21ex, p21in, p20, p11ex,
                     p11in, ie, theta, vreset, refsteps, noise_sd, group, part_lo, ptr, tgt, w,
                     delays, dc, keys, kn, wn, fn, zig_r, t0, n_steps, period, counts, v_rec,
                     s_rec, n_threads);
  } else {
    TORCH_CHECK(v.scalar_type() == torch::kFloat32, "run_window: float64 or float32 only");
    run_impl<float>(v, iex, iin, i0, refr, raster, noise_cur, p22, p21ex, p21in, p20, p11ex,
                    p11in, ie, theta, vreset, refsteps, noise_sd, group, part_lo, ptr, tgt, w,
                    delays, dc, keys, kn, wn, fn, zig_r, t0, n_steps, period, counts, v_rec,
                    s_rec, n_threads);
  }
}

PYBIND11_MODULE(TORCH_EXTENSION_NAME, m) {
  m.def("run_window", &run_window, "advance a batch of reservoir networks by n_steps (in place)");
}
