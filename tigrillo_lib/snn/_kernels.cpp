// Fused window of the spiking reservoir: iaf_psc_exp (NEST order), event-driven delivery
// from a bit-packed spike history (runs of one weight onto a 32-neuron mask, see RunSyn; or
// 4-byte compact / 12-byte plain synapses, see CompactSyn, PlainSyn), counter-based
// ziggurat noise (8 hashes at once with AVX-512, see draw16). Mirrors
// tigrillo_lib/snn/reservoir.py::_run_torch operation by operation (same bits) on every
// instruction set it is built for.
//
// Work unit = (network b, target part p): part p owns neurons [lo_p, hi_p) of every network
// (boundaries multiples of 64), updates them, and delivers the synapses onto them. Units are
// spread over OpenMP threads with one barrier per step, so the result does not depend on
// the number of threads. With one part: whole networks per thread, no barrier; and a single
// network on >= 2 threads draws its noise ahead on the second thread (run_pipelined).
#include <torch/extension.h>
#include <omp.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <thread>
#include <type_traits>
#include <vector>

#include <immintrin.h>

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
  const int32_t* kn32;  // kn as int32 (every entry is below 2^31), for the vector gather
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
      torch::Tensor ptr, torch::Tensor tgt, torch::Tensor w, torch::Tensor syn,                 \
      torch::Tensor wtab, int64_t n_neg, torch::Tensor delays, torch::Tensor dc_tab,            \
      torch::Tensor keys, torch::Tensor kn, torch::Tensor wn, torch::Tensor fn, double zig_r,   \
      int64_t t0, int64_t n_steps, int64_t period, torch::Tensor counts, torch::Tensor v_rec,   \
      torch::Tensor s_rec, int64_t n_threads, torch::Tensor runs, torch::Tensor rptr, int64_t mode

#define KERNEL_PASS                                                                           \
  v, iex, iin, i0, refr, raster, noise_cur, ntype, tp22, tp21ex, tp21in, tp20, tp11ex, tp11in, \
      tie, ttheta, tvreset, trefsteps, tsd, group, part_lo, ptr, tgt, w, syn, wtab, n_neg,      \
      delays, dc_tab, keys, kn, wn, fn, zig_r, t0, n_steps, period, counts, v_rec, s_rec,       \
      n_threads, runs, rptr, mode

// A run of consecutive neurons [a0, a1) that share constants: `ty` is the type of its first
// neuron (every neuron of the run has the same values in the tables the run was merged on).
struct Run {
  int64_t a0, a1;
  int ty;
};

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
  const std::vector<Run>* upd;    // runs of one set of neuron constants and DC
  const std::vector<Run>* noisy;  // runs of one noise SD > 0
  const T* DCT;                   // [B, n_types] held DC of every neuron type (this window)
  const int64_t* PTR;
  const int32_t* TGT;  // target slot: neuron index, + n for inhibitory (negative) weights
  const T* WT;
  // compact layout (NNEG >= 0): synapse q is SYN[q] = post | index << 16 into the weight table
  // WTAB, whose first NNEG entries are the negative (inhibitory) weights
  const uint32_t* SYN;
  const T* WTAB;
  int64_t NNEG;
  // run layout (MODE 2): record (part, delay class, pre) holds runs RPTR[r] .. RPTR[r + 1] of
  // RUNS, each mask | (base / 8) << 32 | weight index << 45 | edge << 63 (see RunSyn)
  const uint64_t* RUNS;
  const int64_t* RPTR;
  int64_t MODE;  // 0 plain, 1 compact, 2 runs
  const int64_t* DL;
  const int64_t* KEYS;
  int32_t* CNT;
  T* VREC;
  uint8_t* SREC;
  Zig zg;
};

// c ? a : b as bit operations, so that the compiler vectorises the neuron loop (a branch on c
// would stop it); the same value either way.
template <typename T>
inline T select(bool c, T a, T b) {
  using U = std::conditional_t<sizeof(T) == 8, uint64_t, uint32_t>;
  U ua, ub;
  std::memcpy(&ua, &a, sizeof(T));
  std::memcpy(&ub, &b, sizeof(T));
  const U m = -(U)c;
  const U u = (ua & m) | (ub & ~m);
  T out;
  std::memcpy(&out, &u, sizeof(T));
  return out;
}

// Merge consecutive segments (runs of one neuron type) whose types agree on `same`.
template <typename F>
std::vector<Run> merge_runs(const int64_t* seg, int64_t n_seg, const uint8_t* ty, F same) {
  std::vector<Run> out;
  for (int64_t g = 0; g < n_seg; ++g) {
    const int t = ty[seg[g]];
    if (!out.empty() && out.back().a1 == seg[g] && same(out.back().ty, t))
      out.back().a1 = seg[g + 1];
    else
      out.push_back(Run{seg[g], seg[g + 1], t});
  }
  return out;
}

// The neuron update of one run [a0, a1) of neurons with the same constants and DC, in NEST's
// order: refractory neurons keep V and count down, the others integrate; the currents decay;
// i_0 takes this step's DC + noise (it acts from the next step). A separate function with plain
// restrict pointers, one element width and the select as bit operations: the compiler
// vectorises it.
template <typename T>
void update_run(T* __restrict__ V, T* __restrict__ IEX, T* __restrict__ IIN, T* __restrict__ I0,
                const T* __restrict__ NC, int32_t* __restrict__ R, int64_t a0, int64_t a1, T p22,
                T p21e, T p21i, T p20, T p11e, T p11i, T ie, T dc) {
  for (int64_t i = a0; i < a1; ++i) {
    const T v0 = V[i];
    const T vn = v0 * p22 + IEX[i] * p21e + IIN[i] * p21i + (ie + I0[i]) * p20;
    const int32_t r = R[i];
    V[i] = select(r != 0, v0, vn);
    R[i] = r - (r != 0);
    IEX[i] = IEX[i] * p11e;
    IIN[i] = IIN[i] * p11i;
    I0[i] = dc + NC[i];
  }
}

// Bit q of the result: V[q] >= th, for the 64 neurons V[0..63].
template <typename T>
inline uint64_t above64_scalar(const T* V, T th) {
  uint64_t m = 0;
  for (int q = 0; q < 64; ++q) m |= (uint64_t)(V[q] >= th) << q;
  return m;
}
inline uint64_t above64(const double* V, double th) {
#if defined(__AVX2__)
  const __m256d t = _mm256_set1_pd(th);
  uint64_t m = 0;
  for (int q = 0; q < 16; ++q)
    m |= (uint64_t)_mm256_movemask_pd(_mm256_cmp_pd(_mm256_loadu_pd(V + 4 * q), t, _CMP_GE_OQ))
         << (4 * q);
  return m;
#else
  return above64_scalar(V, th);
#endif
}
inline uint64_t above64(const float* V, float th) {
#if defined(__AVX2__)
  const __m256 t = _mm256_set1_ps(th);
  uint64_t m = 0;
  for (int q = 0; q < 8; ++q)
    m |= (uint64_t)(uint32_t)_mm256_movemask_ps(_mm256_cmp_ps(_mm256_loadu_ps(V + 8 * q), t, _CMP_GE_OQ))
         << (8 * q);
  return m;
#else
  return above64_scalar(V, th);
#endif
}

inline double zig_fast(int64_t hz, uint64_t key2, uint64_t cc, const Zig& zg) {
  const int64_t iz = hz & 127;
  const int64_t ahz = hz < 0 ? -hz : hz;
  return ahz < zg.kn[iz] ? (double)hz * zg.wn[iz] : gauss_rest(hz, key2, cc, zg);
}

#if defined(__AVX512F__) && defined(__AVX512DQ__) && defined(__AVX512VL__)
#define TIGRILLO_AVX512 1
// Samples cc .. cc + 15 (cc even, cc = cbase + i) of stream key, times sd, into out[i..i+16):
// the words of 8 consecutive pairs hashed at once (AVX-512DQ has the 64-bit multiply) and the
// ziggurat's fast path vectorised. A lane that leaves the fast path (about 1 in 80) is
// appended to (pend_i, pend_hz) without a branch, for the scalar code to finish (gauss_rest):
// a branch per block costs more than the compress. Lane-wise these are the scalar operations,
// so the same bits as the pair loop.
template <typename T>
inline void draw16(uint64_t key, uint64_t cc, int32_t i, double sd, const Zig& zg, T* out,
                   int32_t* pend_i, int32_t* pend_hz, int64_t& n_pend) {
  const __m512i lane_golden = _mm512_mullo_epi64(_mm512_set_epi64(7, 6, 5, 4, 3, 2, 1, 0),
                                                 _mm512_set1_epi64((int64_t)GOLDEN));
  __m512i z = _mm512_add_epi64(_mm512_set1_epi64((int64_t)(key + (cc >> 1) * GOLDEN)), lane_golden);
  z = _mm512_mullo_epi64(_mm512_xor_si512(z, _mm512_srli_epi64(z, 30)),
                         _mm512_set1_epi64((int64_t)0xBF58476D1CE4E5B9ULL));
  z = _mm512_mullo_epi64(_mm512_xor_si512(z, _mm512_srli_epi64(z, 27)),
                         _mm512_set1_epi64((int64_t)0x94D049BB133111EBULL));
  z = _mm512_xor_si512(z, _mm512_srli_epi64(z, 31));
  // high halves: the even samples, low halves: the odd ones
  const __m256i hz[2] = {_mm512_cvtepi64_epi32(_mm512_srli_epi64(z, 32)), _mm512_cvtepi64_epi32(z)};
  __m512d g[2];
  __mmask8 slow[2];
  const __m512d vsd = _mm512_set1_pd(sd);
  for (int h = 0; h < 2; ++h) {
    const __m256i iz = _mm256_and_si256(hz[h], _mm256_set1_epi32(127));
    // |hz| as unsigned (|INT32_MIN| = 2^31) below kn[iz] (< 2^31): the scalar int64 test
    const __m256i kn = _mm256_i32gather_epi32(zg.kn32, iz, 4);
    slow[h] = (__mmask8)~_mm256_cmplt_epu32_mask(_mm256_abs_epi32(hz[h]), kn);
    g[h] = _mm512_mul_pd(vsd, _mm512_mul_pd(_mm512_cvtepi32_pd(hz[h]), _mm512_i32gather_pd(iz, zg.wn, 8)));
  }
  T* o = out + i;
  if constexpr (std::is_same_v<T, double>) {
    _mm512_storeu_pd(o, _mm512_permutex2var_pd(g[0], _mm512_set_epi64(11, 3, 10, 2, 9, 1, 8, 0), g[1]));
    _mm512_storeu_pd(o + 8, _mm512_permutex2var_pd(g[0], _mm512_set_epi64(15, 7, 14, 6, 13, 5, 12, 4), g[1]));
  } else {
    _mm512_storeu_ps(o, _mm512_permutex2var_ps(
                            _mm512_castps256_ps512(_mm512_cvtpd_ps(g[0])),
                            _mm512_set_epi32(23, 7, 22, 6, 21, 5, 20, 4, 19, 3, 18, 2, 17, 1, 16, 0),
                            _mm512_castps256_ps512(_mm512_cvtpd_ps(g[1]))));
  }
  const __mmask16 sm = (__mmask16)((unsigned)slow[0] | ((unsigned)slow[1] << 8));
  const __m512i idx = _mm512_add_epi32(
      _mm512_set1_epi32(i), _mm512_set_epi32(15, 13, 11, 9, 7, 5, 3, 1, 14, 12, 10, 8, 6, 4, 2, 0));
  const __m512i hzz = _mm512_inserti64x4(_mm512_castsi256_si512(hz[0]), hz[1], 1);
  _mm512_storeu_si512(pend_i + n_pend, _mm512_maskz_compress_epi32(sm, idx));
  _mm512_storeu_si512(pend_hz + n_pend, _mm512_maskz_compress_epi32(sm, hzz));
  n_pend += __builtin_popcount((unsigned)sm);
}
#endif

// The noise draw of step t for neurons [lo, hi) of network b into out[lo, hi) (neurons that get
// no noise are left alone): sample cc = cbase + i is half (cc & 1) of the hash word of pair
// cc >> 1 (high half for even cc), as noise.py defines it.
template <typename T>
void draw_noise(const Ctx<T>& c, int64_t b, int64_t lo, int64_t hi, int64_t t,
                T* __restrict__ out) {
  const int64_t n = c.n;
  const uint64_t key = (uint64_t)c.KEYS[b];
  const uint64_t key2 = key ^ KEY2_XOR;
  const uint64_t cbase = (uint64_t)(t / c.period) * (uint64_t)n;
  for (const Run& run : *c.noisy) {
    const int64_t a0 = std::max(lo, run.a0), a1 = std::min(hi, run.a1);
    if (a0 >= a1) continue;
    const double sd = c.SD[run.ty];
    int64_t i = a0;
    if ((cbase + (uint64_t)i) & 1) {  // odd first sample: low half of its pair's word
      const uint64_t cc = cbase + (uint64_t)i;
      const uint64_t word = mix64(key + (cc >> 1) * GOLDEN);
      out[i] = (T)(sd * zig_fast((int64_t)(int32_t)(uint32_t)word, key2, cc, c.zg));
      ++i;
    }
#ifdef TIGRILLO_AVX512
    if (i + 16 <= a1) {
      // room for every sample of the run plus one block's full-width compress store
      thread_local std::vector<int32_t> pend_i, pend_hz;
      if ((int64_t)pend_i.size() < a1 - i + 16) {
        pend_i.resize((size_t)(a1 - i + 16));
        pend_hz.resize((size_t)(a1 - i + 16));
      }
      int64_t n_pend = 0;
      for (; i + 16 <= a1; i += 16)
        draw16<T>(key, cbase + (uint64_t)i, (int32_t)i, sd, c.zg, out, pend_i.data(), pend_hz.data(), n_pend);
      for (int64_t q = 0; q < n_pend; ++q) {
        const int64_t j = pend_i[(size_t)q];
        out[j] = (T)(sd * gauss_rest((int64_t)pend_hz[(size_t)q], key2, cbase + (uint64_t)j, c.zg));
      }
    }
#endif
    for (; i + 1 < a1; i += 2) {
      const uint64_t cc = cbase + (uint64_t)i;
      const uint64_t word = mix64(key + (cc >> 1) * GOLDEN);
      const double g0 = zig_fast((int64_t)(int32_t)(uint32_t)(word >> 32), key2, cc, c.zg);
      const double g1 = zig_fast((int64_t)(int32_t)(uint32_t)word, key2, cc + 1, c.zg);
      out[i] = (T)(sd * g0);
      out[i + 1] = (T)(sd * g1);
    }
    if (i < a1) {  // even last sample: high half
      const uint64_t cc = cbase + (uint64_t)i;
      const uint64_t word = mix64(key + (cc >> 1) * GOLDEN);
      out[i] = (T)(sd * zig_fast((int64_t)(int32_t)(uint32_t)(word >> 32), key2, cc, c.zg));
    }
  }
}

// The two synapse layouts the delivery reads. Plain: target slot (neuron index, + n for an
// inhibitory weight) and weight per synapse, 12 bytes (float64). Compact: one word per
// synapse, post | index << 16 into the table of the network's distinct weights (those of a
// population pair are one), the first n_neg of them negative; 4 bytes, so that the synapse
// arrays of a paper-scale network fit in L2. Same weights in the same order: the same bits.
template <typename T>
struct PlainSyn {
  const int32_t* __restrict__ TGT;
  const T* __restrict__ WT;
  int64_t n;
  void prefetch(int64_t q) const {
    __builtin_prefetch(TGT + q);
    __builtin_prefetch(WT + q);
  }
  void add(int64_t q, T* const* cur) const {
    const int32_t slot = TGT[q];
    const bool inh = slot >= n;
    cur[inh][slot - (inh ? n : 0)] += WT[q];
  }
};
template <typename T>
struct CompactSyn {
  const uint32_t* __restrict__ SYN;
  const T* __restrict__ WTAB;
  uint32_t n_neg;
  void prefetch(int64_t q) const { __builtin_prefetch(SYN + q); }
  // the channel by indexing (no branch: runs of both signs interleave)
  void add(int64_t q, T* const* cur) const {
    const uint32_t sv = SYN[q], wi = sv >> 16;
    cur[wi < n_neg][sv & 0xFFFFu] += WTAB[wi];
  }
};

// Run layout: one word per run of synapses of one weight onto targets base + q for the set
// bits q of a 32-bit mask, base a multiple of one vector (reservoir.py::_run_layout). With
// AVX-512 a run is 4 (float64) or 2 (float32) vector adds of the one weight masked to its
// targets, whatever their count: no branch on the count, whose mispredictions cost more than
// the adds at ~5 targets a run. The vectors are loaded and stored whole (the other lanes
// unchanged): a masked store does not forward to a later load of the same neurons, which
// then waits for it to reach the cache, and the runs of the neurons of one presynaptic
// population hit the same vectors one after the other. A run marked `edge` (bit 63) reaches
// beyond its part, whose neighbours belong to another thread: masked loads and stores. The
// channel is the weight's sign. Lane-wise the same IEEE additions as one at a time.
template <typename T>
struct RunSyn {
  const uint64_t* __restrict__ RUNS;
  const T* __restrict__ WTAB;
  void prefetch(int64_t q) const {
    __builtin_prefetch(RUNS + q);
    __builtin_prefetch(RUNS + q + 8);
    __builtin_prefetch(RUNS + q + 16);
  }
  void add(int64_t q, T* const* cur) const {
    const uint64_t r = RUNS[q];
    const T w = WTAB[(r >> 45) & 0x3FFFFu];
    T* __restrict__ c = cur[w < T(0)] + ((r >> 29) & (0x1FFFu << 3));
    uint32_t m = (uint32_t)r;
#ifdef TIGRILLO_AVX512
    const bool edge = (int64_t)r < 0;
    if constexpr (std::is_same_v<T, double>) {
      const __m512d wv = _mm512_set1_pd(w);
      if (__builtin_expect(!edge, 1)) {
        // whole vectors: a later run onto these neurons gets them by store forwarding
        for (int j = 0; j < 4; ++j) {
          const __m512d x = _mm512_loadu_pd(c + 8 * j);
          _mm512_storeu_pd(c + 8 * j, _mm512_mask_add_pd(x, (__mmask8)(m >> (8 * j)), x, wv));
        }
      } else {
        for (int j = 0; j < 4; ++j) {
          const __mmask8 k = (__mmask8)(m >> (8 * j));
          const __m512d x = _mm512_maskz_loadu_pd(k, c + 8 * j);
          _mm512_mask_storeu_pd(c + 8 * j, k, _mm512_add_pd(x, wv));
        }
      }
    } else {
      const __m512 wv = _mm512_set1_ps(w);
      if (__builtin_expect(!edge, 1)) {
        for (int j = 0; j < 2; ++j) {
          const __m512 x = _mm512_loadu_ps(c + 16 * j);
          _mm512_storeu_ps(c + 16 * j, _mm512_mask_add_ps(x, (__mmask16)(m >> (16 * j)), x, wv));
        }
      } else {
        for (int j = 0; j < 2; ++j) {
          const __mmask16 k = (__mmask16)(m >> (16 * j));
          const __m512 x = _mm512_maskz_loadu_ps(k, c + 16 * j);
          _mm512_mask_storeu_ps(c + 16 * j, k, _mm512_add_ps(x, wv));
        }
      }
    }
#else
    while (m) {
      c[__builtin_ctz(m)] += w;
      m &= m - 1;
    }
#endif
  }
};
// Add the synapses of the spiking presynaptic neurons pre[0..ns) (entries pk[j]..pk[j+1] of
// the synapse arrays) onto the currents. The runs sit anywhere in the synapse arrays: fetch
// the next ones' first lines early.
template <typename T, typename Syn, int64_t AHEAD = 4>
inline void deliver(const int64_t* __restrict__ pk, const int64_t* __restrict__ pre, int64_t ns,
                    const Syn& syn, T* IEX, T* IIN) {
  T* const cur[2] = {IEX, IIN};
  for (int64_t a = 0; a < std::min(ns, 2 * AHEAD); ++a) __builtin_prefetch(pk + pre[a]);
  for (int64_t a = 0; a < ns; ++a) {
    if (a + 2 * AHEAD < ns) __builtin_prefetch(pk + pre[a + 2 * AHEAD]);
    if (a + AHEAD < ns) syn.prefetch(pk[pre[a + AHEAD]]);
    const int64_t j = pre[a];
    const int64_t e = pk[j + 1];
    for (int64_t q = pk[j]; q < e; ++q) syn.add(q, cur);
  }
}

// One step of one unit (network b, part p): noise, neuron update, delivery, threshold.
// Per-thread scratch: `pre` >= n entries. `noise`: this step's noise row of network b (n
// values, drawn ahead), or nullptr to draw it here into the state.
template <typename T>
__attribute__((noinline)) void unit_step(const Ctx<T>& c, int64_t b, int64_t p, int64_t s,
                                         int64_t* __restrict__ pre, const T* noise) {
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
  // 1. noise: drawn here every `period` steps, or given (drawn ahead by another thread)
  if (noise == nullptr) {
    if (t % c.period == 0) draw_noise<T>(c, b, lo, hi, t, NC);
    noise = NC;
  }
  // 2. the neurons (update_run)
  for (const Run& run : *c.upd) {
    const int64_t a0 = std::max(lo, run.a0), a1 = std::min(hi, run.a1);
    if (a0 >= a1) continue;
    const int ty = run.ty;
    const T* dct = c.DCT + b * c.NT;
    const T p22 = c.P22[ty], p21e = c.P21E[ty], p21i = c.P21I[ty], p20 = c.P20[ty];
    const T p11e = c.P11E[ty], p11i = c.P11I[ty], ie = c.IE[ty];
    update_run<T>(V, IEX, IIN, I0, noise, R, a0, a1, p22, p21e, p21i, p20, p11e, p11i, ie, dct[ty]);
  }
  // 3. deliver the spikes emitted `delay` steps ago onto this part's (decayed) currents; they
  //    act on V from the next step.
  for (int64_t k = 0; k < c.K; ++k) {
    const int64_t d = c.DL[k];
    if (t - d < 0) continue;
    const int64_t* row = c.RAS + (b * c.L + (t - d) % c.L) * c.W;
    const int64_t* pk = c.PTR + (p * c.K + k) * c.G1 + off;
    // the spiking presynaptic neurons of that step, then their synapse runs
    int64_t ns = 0;
    for (int64_t wi = 0; wi < c.W; ++wi) {
      uint64_t bits = (uint64_t)row[wi];
      while (bits) {
        pre[ns++] = wi * 64 + __builtin_ctzll(bits);
        bits &= bits - 1;
      }
    }
    if (c.MODE == 2)  // records of ~16 runs: 3 lines, 12 records ahead (measured best of 2-24)
      deliver<T, RunSyn<T>, 12>(c.RPTR + (p * c.K + k) * c.G1 + off, pre, ns, RunSyn<T>{c.RUNS, c.WTAB}, IEX,
                                IIN);
    else if (c.MODE == 1)
      deliver<T>(pk, pre, ns, CompactSyn<T>{c.SYN, c.WTAB, (uint32_t)c.NNEG}, IEX, IIN);
    else
      deliver<T>(pk, pre, ns, PlainSyn<T>{c.TGT, c.WT, n}, IEX, IIN);
  }
  // 4. threshold: this step's spike row (this part's words; parts start at multiples of 64),
  //    reset, refractoriness, counts
  int64_t* row_now = c.RAS + (b * c.L + t % c.L) * c.W;
  int32_t* cnt = c.CNT + ((b * c.P + p) * c.n_steps + s) * c.G;
  for (int64_t wi = lo / 64; wi < (hi + 63) / 64; ++wi) row_now[wi] = 0;
  for (const Run& run : *c.upd) {
    const int64_t a0 = std::max(lo, run.a0), a1 = std::min(hi, run.a1);
    if (a0 >= a1) continue;
    const T th = c.TH[run.ty], vr = c.VR[run.ty];
    const int32_t rs = c.RS[run.ty];
    for (int64_t i = a0; i < a1;) {
      const int64_t wi = i >> 6, wend = std::min(a1, (wi + 1) * 64);
      uint64_t m = 0;
      if (wend - i == 64) {
        m = above64(V + i, th);
      } else {
        for (int64_t j = i; j < wend; ++j) m |= (uint64_t)(V[j] >= th) << (j & 63);
      }
      row_now[wi] |= (int64_t)m;
      while (m) {
        const int64_t j = wi * 64 + __builtin_ctzll(m);
        m &= m - 1;
        V[j] = vr;
        R[j] = rs;
        if (c.GRP[j] >= 0) cnt[c.GRP[j]] += 1;
      }
      i = wend;
    }
  }
  if (c.rec_v)
    for (int64_t i = lo; i < hi; ++i) c.VREC[(b * c.n_steps + s) * n + i] = V[i];
  if (c.rec_s)
    for (int64_t i = lo; i < hi; ++i)
      c.SREC[(b * c.n_steps + s) * n + i] = (uint8_t)(((uint64_t)row_now[i >> 6] >> (i & 63)) & 1);
}

// One network on two threads without a barrier per step: thread 1 draws the noise rows of the
// window's draw steps ahead into a ring of rows, thread 0 runs the network on them. The rows
// are the same numbers the network would draw itself (same function, same counters).
template <typename T>
void run_pipelined(const Ctx<T>& c, int64_t n_steps) {
  const int64_t n = c.n;
  std::vector<int64_t> draws;  // the steps of this window that draw noise
  for (int64_t s = 0; s < n_steps; ++s)
    if ((c.t0 + s) % c.period == 0) draws.push_back(s);
  const int64_t M = (int64_t)draws.size();
  const int64_t D = std::max<int64_t>(2, std::min<int64_t>(M, 8));  // >= 2: one in use, one drawn
  // every row starts as the state's noise: neurons without noise keep their value in all rows
  std::vector<T> ring((size_t)(D * n));
  for (int64_t r = 0; r < D; ++r) std::memcpy(ring.data() + r * n, c.NC, sizeof(T) * (size_t)n);
  std::atomic<int64_t> produced{0};  // rows [0, produced) are drawn
  std::atomic<int64_t> in_use{-1};   // the row the network reads; rows before it are free
  auto wait_until = [](auto ready) {
    int spins = 0;
    while (!ready())
      if (++spins > 64) std::this_thread::yield();
  };
  bool alone = false;
#pragma omp parallel num_threads(2)
  {
    const int tid = omp_get_thread_num();
    if (omp_get_num_threads() < 2) {
      alone = true;  // no second thread after all: the plain path
    } else if (tid == 1) {
      for (int64_t m = 0; m < M; ++m) {
        // slot m % D held row m - D: free once the network reads a later row
        wait_until([&] { return m < D || in_use.load(std::memory_order_acquire) > m - D; });
        draw_noise<T>(c, 0, 0, n, c.t0 + draws[(size_t)m], ring.data() + (m % D) * n);
        produced.store(m + 1, std::memory_order_release);
      }
    } else {
      std::vector<int64_t> pre((size_t)n);
      const T* row = c.NC;  // until the window's first draw: the state's noise
      int64_t m = 0;
      for (int64_t s = 0; s < n_steps; ++s) {
        if (m < M && draws[(size_t)m] == s) {
          wait_until([&] { return produced.load(std::memory_order_acquire) > m; });
          row = ring.data() + (m % D) * n;
          in_use.store(m, std::memory_order_release);
          ++m;
        }
        unit_step<T>(c, 0, 0, s, pre.data(), row);
      }
      // the state keeps the last draw (it holds until the next one)
      if (M > 0) std::memcpy(c.NC, row, sizeof(T) * (size_t)n);
    }
  }
  if (alone) {
    std::vector<int64_t> pre((size_t)n);
    for (int64_t s = 0; s < n_steps; ++s) unit_step<T>(c, 0, 0, s, pre.data(), nullptr);
  }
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
  c.PTR = ptr.data_ptr<int64_t>();
  c.TGT = tgt.data_ptr<int32_t>();
  c.WT = w.data_ptr<T>();
  c.NNEG = n_neg;
  c.SYN = n_neg >= 0 && syn.numel() > 0 ? reinterpret_cast<const uint32_t*>(syn.data_ptr<int32_t>()) : nullptr;
  c.WTAB = n_neg >= 0 || mode == 2 ? wtab.data_ptr<T>() : nullptr;  // runs: their own table
  c.MODE = mode;
  TORCH_CHECK(mode >= 0 && mode <= 2, "run_window: mode 0 (plain), 1 (compact) or 2 (runs)");
  TORCH_CHECK(mode != 1 || n_neg >= 0, "run_window: the compact layout needs n_neg >= 0");
  c.RUNS = mode == 2 ? reinterpret_cast<const uint64_t*>(runs.data_ptr<int64_t>()) : nullptr;
  c.RPTR = mode == 2 ? rptr.data_ptr<int64_t>() : nullptr;
  c.DL = delays.data_ptr<int64_t>();
  c.KEYS = keys.data_ptr<int64_t>();
  c.CNT = counts.data_ptr<int32_t>();
  c.VREC = c.rec_v ? v_rec.data_ptr<T>() : nullptr;
  c.SREC = c.rec_s ? s_rec.data_ptr<uint8_t>() : nullptr;
  int32_t kn32[128];
  for (int q = 0; q < 128; ++q) kn32[q] = (int32_t)kn.data_ptr<int64_t>()[q];
  c.zg = Zig{kn.data_ptr<int64_t>(), kn32, wn.data_ptr<double>(), fn.data_ptr<double>(), zig_r};

  const int64_t n = c.n;
  const int64_t* SEG = seg.data_ptr<int64_t>();
  const int64_t n_seg = seg.size(0) - 1;
  c.DCT = dc_tab.data_ptr<T>();
  auto same_dc = [&](int a, int b) {  // in every network of the batch (the DC is per window)
    for (int64_t bb = 0; bb < c.B; ++bb)
      if (c.DCT[bb * c.NT + a] != c.DCT[bb * c.NT + b]) return false;
    return true;
  };
  const std::vector<Run> upd = merge_runs(SEG, n_seg, c.TY, [&](int a, int b) {
    return c.P22[a] == c.P22[b] && c.P21E[a] == c.P21E[b] && c.P21I[a] == c.P21I[b] &&
           c.P20[a] == c.P20[b] && c.P11E[a] == c.P11E[b] && c.P11I[a] == c.P11I[b] &&
           c.IE[a] == c.IE[b] && c.TH[a] == c.TH[b] && c.VR[a] == c.VR[b] && c.RS[a] == c.RS[b] &&
           same_dc(a, b);
  });
  std::vector<Run> noisy;
  for (const Run& r : merge_runs(SEG, n_seg, c.TY, [&](int a, int b) { return c.SD[a] == c.SD[b]; }))
    if (c.SD[r.ty] > 0.0) noisy.push_back(r);
  c.upd = &upd;
  c.noisy = &noisy;
  const int64_t units = c.B * c.P;
  const int nt = (int)std::max<int64_t>(1, std::min<int64_t>(n_threads, units));
  if (c.P == 1 && c.B == 1 && n_threads >= 2 && !noisy.empty()) {
    run_pipelined<T>(c, n_steps);
    return;
  }
  if (c.P == 1) {
    // whole networks are independent: no barrier, each thread runs its networks to the end
#pragma omp parallel num_threads(nt)
    {
      std::vector<int64_t> pre((size_t)n);
#pragma omp for schedule(static)
      for (int64_t b = 0; b < c.B; ++b)
        for (int64_t s = 0; s < n_steps; ++s) unit_step<T>(c, b, 0, s, pre.data(), nullptr);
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
    std::vector<int64_t> pre((size_t)n);
    for (int64_t s = 0; s < n_steps; ++s) {
      for (int64_t u = tid; u < units; u += nth)
        unit_step<T>(c, u / c.P, u % c.P, s, pre.data(), nullptr);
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
