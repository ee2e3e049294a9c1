#include "hybridmap/depth/plane_sweep.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#elif defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace hybridmap {

namespace {

constexpr int kGroupPlanes = 8;  // planes swept by one task (one cache line of costs per pixel)
constexpr float kNoMatchCost = 1.0f;   // 1 - ZNCC for an uncorrelated (or unseen) match
constexpr float kQuantScale = 100.0f;  // source costs are stored as uint8 cost * 100
// The cost volumes are fixed point, cost * kCostScale in uint16 (a cost in [0, 2] is at most 200,
// a path value at most 200 + p2, the sum of 8 paths within 16 bits for p2 <= 50).
constexpr float kCostScale = 100.0f;

// The hot loops are compiled twice, for AVX2 and for the baseline, chosen at run time by the
// CPU's features.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define HM_VECTOR_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define HM_VECTOR_CLONES
#endif

/// Warps one row: out[x] = source at the homography image of reference pixel (x, y), bilinear;
/// valid[x] = whether that lies inside the source (in front of it). The homogeneous source
/// point is (m0 x + c0, m1 x + c1, m2 x + c2).
HM_VECTOR_CLONES
void WarpRow(const float* __restrict src, int w, int h, float m0, float m1, float m2, float c0,
             float c1, float c2, float* __restrict out, std::uint8_t* __restrict valid, int count) {
  const float max_u = static_cast<float>(w - 1), max_v = static_cast<float>(h - 1);
  const float clamp_u = max_u - 1e-3f, clamp_v = max_v - 1e-3f;
  for (int x = 0; x < count; ++x) {
    const float xf = static_cast<float>(x);
    const float hz = m2 * xf + c2;
    const float iz = 1.0f / std::max(hz, 1e-6f);
    const float u = (m0 * xf + c0) * iz, v = (m1 * xf + c1) * iz;
    valid[x] = static_cast<std::uint8_t>((hz > 1e-6f) & (u >= 0.0f) & (v >= 0.0f) & (u <= max_u) &
                                         (v <= max_v));
    const float uc = std::min(std::max(u, 0.0f), clamp_u);
    const float vc = std::min(std::max(v, 0.0f), clamp_v);
    const int x0 = static_cast<int>(uc), y0 = static_cast<int>(vc);
    const float fx = uc - static_cast<float>(x0), fy = vc - static_cast<float>(y0);
    const int idx = y0 * w + x0;
    const float p00 = src[idx], p01 = src[idx + 1], p10 = src[idx + w], p11 = src[idx + w + 1];
    const float top = p00 + fx * (p01 - p00);
    const float bottom = p10 + fx * (p11 - p10);
    out[x] = top + fy * (bottom - top);
  }
}

#if defined(__x86_64__) && defined(__GNUC__)
#define HM_HAVE_AVX2_PATHS 1
std::atomic<bool> portable_only{false};  // testing: the portable loops only
bool HasAvx2Fma() {
  static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return has && !portable_only.load(std::memory_order_relaxed);
}

/// WarpRow with AVX2 gathers, 8 pixels at a time (the compiler does not vectorise the taps).
__attribute__((target("avx2,fma"))) void WarpRowAvx2(const float* __restrict src, int w, int h,
                                                     float m0, float m1, float m2, float c0,
                                                     float c1, float c2, float* __restrict out,
                                                     std::uint8_t* __restrict valid) {
  const float max_u = static_cast<float>(w - 1), max_v = static_cast<float>(h - 1);
  const __m256 vmax_u = _mm256_set1_ps(max_u), vmax_v = _mm256_set1_ps(max_v);
  const __m256 clamp_u = _mm256_set1_ps(max_u - 1e-3f), clamp_v = _mm256_set1_ps(max_v - 1e-3f);
  const __m256 zero = _mm256_setzero_ps(), eps = _mm256_set1_ps(1e-6f), one = _mm256_set1_ps(1);
  const __m256i vw = _mm256_set1_epi32(w);
  const __m256 lane = _mm256_setr_ps(0, 1, 2, 3, 4, 5, 6, 7);
  // 8 pixels at a time (the caller ensures w >= 8); the last block overlaps the one before it,
  // which writes the same values again.
  for (int block = 0; block < w; block += 8) {
    const int x = std::min(block, w - 8);
    const __m256 xf = _mm256_add_ps(_mm256_set1_ps(static_cast<float>(x)), lane);
    const __m256 hz = _mm256_fmadd_ps(_mm256_set1_ps(m2), xf, _mm256_set1_ps(c2));
    const __m256 iz = _mm256_div_ps(one, _mm256_max_ps(hz, eps));
    const __m256 u = _mm256_mul_ps(_mm256_fmadd_ps(_mm256_set1_ps(m0), xf, _mm256_set1_ps(c0)), iz);
    const __m256 v = _mm256_mul_ps(_mm256_fmadd_ps(_mm256_set1_ps(m1), xf, _mm256_set1_ps(c1)), iz);
    __m256 ok = _mm256_and_ps(
        _mm256_cmp_ps(hz, eps, _CMP_GT_OQ),
        _mm256_and_ps(_mm256_cmp_ps(u, zero, _CMP_GE_OQ), _mm256_cmp_ps(v, zero, _CMP_GE_OQ)));
    ok = _mm256_and_ps(ok, _mm256_and_ps(_mm256_cmp_ps(u, vmax_u, _CMP_LE_OQ),
                                         _mm256_cmp_ps(v, vmax_v, _CMP_LE_OQ)));
    const int bits = _mm256_movemask_ps(ok);
    for (int k = 0; k < 8; ++k) valid[x + k] = static_cast<std::uint8_t>((bits >> k) & 1);
    const __m256 uc = _mm256_min_ps(_mm256_max_ps(u, zero), clamp_u);
    const __m256 vc = _mm256_min_ps(_mm256_max_ps(v, zero), clamp_v);
    const __m256i x0 = _mm256_cvttps_epi32(uc), y0 = _mm256_cvttps_epi32(vc);
    const __m256 fx = _mm256_sub_ps(uc, _mm256_cvtepi32_ps(x0));
    const __m256 fy = _mm256_sub_ps(vc, _mm256_cvtepi32_ps(y0));
    const __m256i idx = _mm256_add_epi32(_mm256_mullo_epi32(y0, vw), x0);
    const __m256 p00 = _mm256_i32gather_ps(src, idx, 4);
    const __m256 p01 = _mm256_i32gather_ps(src + 1, idx, 4);
    const __m256 p10 = _mm256_i32gather_ps(src + w, idx, 4);
    const __m256 p11 = _mm256_i32gather_ps(src + w + 1, idx, 4);
    const __m256 top = _mm256_fmadd_ps(fx, _mm256_sub_ps(p01, p00), p00);
    const __m256 bottom = _mm256_fmadd_ps(fx, _mm256_sub_ps(p11, p10), p10);
    _mm256_storeu_ps(out + x, _mm256_fmadd_ps(fy, _mm256_sub_ps(bottom, top), top));
  }
}
#endif

/// Column sums of w, w^2 and r w: add row `add` (warped, with reference row `ref_add`) and, when
/// `sub` is not null, subtract row `sub` (with `ref_sub`).
HM_VECTOR_CLONES
void UpdateColumnSums(const float* __restrict add, const float* __restrict ref_add,
                      const float* __restrict sub, const float* __restrict ref_sub, int w,
                      float* __restrict sw, float* __restrict sww, float* __restrict srw) {
  if (sub == nullptr) {
    for (int x = 0; x < w; ++x) {
      sw[x] += add[x];
      sww[x] += add[x] * add[x];
      srw[x] += add[x] * ref_add[x];
    }
    return;
  }
  for (int x = 0; x < w; ++x) {
    sw[x] += add[x] - sub[x];
    sww[x] += add[x] * add[x] - sub[x] * sub[x];
    srw[x] += add[x] * ref_add[x] - sub[x] * ref_sub[x];
  }
}

/// ZNCC cost (1 - ZNCC in [0, 2]; -1 where the source does not see the centre) of one row from
/// the column sums, for x in [r, w - r); the other pixels get kNoMatchCost. `box` is scratch
/// (3 w floats).
HM_VECTOR_CLONES
void ZnccRow(const float* __restrict sw, const float* __restrict sww, const float* __restrict srw,
             const float* __restrict mean, const float* __restrict inv_std,
             const std::uint8_t* __restrict valid, int w, int r, float inv_area,
             float* __restrict box, float* __restrict cost) {
  for (int x = 0; x < r; ++x) cost[x] = cost[w - 1 - x] = kNoMatchCost;
  float* __restrict a = box;
  float* __restrict b = box + w;
  float* __restrict c = box + 2 * w;
  for (int x = r; x < w - r; ++x) {
    a[x] = sw[x - r];
    b[x] = sww[x - r];
    c[x] = srw[x - r];
  }
  for (int dx = -r + 1; dx <= r; ++dx) {
    for (int x = r; x < w - r; ++x) {
      a[x] += sw[x + dx];
      b[x] += sww[x + dx];
      c[x] += srw[x + dx];
    }
  }
  for (int x = r; x < w - r; ++x) {
    const float mw = a[x] * inv_area;
    const float var_w = std::max(b[x] * inv_area - mw * mw, 0.0f);
    const float cov = c[x] * inv_area - mean[x] * mw;
    const float ncc = cov * inv_std[x] / std::sqrt(var_w + 1.0f);
    const float c_val = std::min(std::max(1.0f - ncc, 0.0f), 2.0f);
    cost[x] = valid[x] != 0 ? c_val : -1.0f;
  }
}

#ifdef HM_HAVE_AVX2_PATHS
/// ZnccRow with AVX2: 1 / sqrt by the approximate reciprocal square root and one Newton step
/// (relative error about 1e-7 against the exact one, far below the cost's 0.01 quantisation).
__attribute__((target("avx2,fma"))) void ZnccRowAvx2(
    const float* __restrict sw, const float* __restrict sww, const float* __restrict srw,
    const float* __restrict mean, const float* __restrict inv_std,
    const std::uint8_t* __restrict valid, int w, int r, float inv_area, float* __restrict cost) {
  for (int x = 0; x < r; ++x) cost[x] = cost[w - 1 - x] = kNoMatchCost;
  const __m256 area = _mm256_set1_ps(inv_area), zero = _mm256_setzero_ps();
  const __m256 one = _mm256_set1_ps(1.0f), two = _mm256_set1_ps(2.0f);
  const __m256 half = _mm256_set1_ps(0.5f), three = _mm256_set1_ps(3.0f);
  const __m256 unseen = _mm256_set1_ps(-1.0f);
  // 8 pixels at a time (the caller ensures w - 2 r >= 8); the last block overlaps the one
  // before it, which writes the same values again.
  const int end = w - r;
  for (int block = r; block < end; block += 8) {
    const int x = std::min(block, end - 8);
    __m256 a = zero, b = zero, c = zero;
    for (int dx = -r; dx <= r; ++dx) {
      a = _mm256_add_ps(a, _mm256_loadu_ps(sw + x + dx));
      b = _mm256_add_ps(b, _mm256_loadu_ps(sww + x + dx));
      c = _mm256_add_ps(c, _mm256_loadu_ps(srw + x + dx));
    }
    const __m256 mw = _mm256_mul_ps(a, area);
    const __m256 var_w = _mm256_max_ps(_mm256_fmsub_ps(b, area, _mm256_mul_ps(mw, mw)), zero);
    const __m256 cov = _mm256_fmsub_ps(c, area, _mm256_mul_ps(_mm256_loadu_ps(mean + x), mw));
    const __m256 q = _mm256_add_ps(var_w, one);
    __m256 y = _mm256_rsqrt_ps(q);
    // Newton: y (3 - q y^2) / 2.
    y = _mm256_mul_ps(_mm256_mul_ps(half, y), _mm256_fnmadd_ps(_mm256_mul_ps(q, y), y, three));
    const __m256 ncc = _mm256_mul_ps(_mm256_mul_ps(cov, _mm256_loadu_ps(inv_std + x)), y);
    const __m256 c_val = _mm256_min_ps(_mm256_max_ps(_mm256_sub_ps(one, ncc), zero), two);
    std::uint64_t v8;
    std::memcpy(&v8, valid + x, 8);
    const __m256i vi = _mm256_cvtepu8_epi32(_mm_cvtsi64_si128(static_cast<long long>(v8)));
    const __m256 seen = _mm256_castsi256_ps(_mm256_cmpgt_epi32(vi, _mm256_setzero_si256()));
    _mm256_storeu_ps(cost + x, _mm256_blendv_ps(unseen, c_val, seen));
  }
}
#endif

/// Fixed-point costs of one row: out[x] = round(row[x] * kCostScale).
HM_VECTOR_CLONES
void QuantiseRow(const float* __restrict row, int w, std::uint16_t* __restrict out) {
  for (int x = 0; x < w; ++x) out[x] = static_cast<std::uint16_t>(row[x] * kCostScale + 0.5f);
}

/// Writes `count` plane rows (rows[j * w + x], plane first + j) into the [pixel][plane] volume
/// row `dst` (dst[x * num_planes + j]); 8 planes by 8x8 transposes.
void WriteGroupRows(const std::uint16_t* __restrict rows, int count, int w, int num_planes,
                    std::uint16_t* __restrict dst) {
#if defined(__SSE2__)
  if (count == 8 && w >= 8) {
    for (int block = 0; block < w; block += 8) {
      const int x = std::min(block, w - 8);  // the last block may overlap the one before
      __m128i r[8];
      for (int j = 0; j < 8; ++j)
        r[j] = _mm_loadu_si128(reinterpret_cast<const __m128i*>(rows + j * w + x));
      const __m128i t0 = _mm_unpacklo_epi16(r[0], r[1]), t1 = _mm_unpackhi_epi16(r[0], r[1]);
      const __m128i t2 = _mm_unpacklo_epi16(r[2], r[3]), t3 = _mm_unpackhi_epi16(r[2], r[3]);
      const __m128i t4 = _mm_unpacklo_epi16(r[4], r[5]), t5 = _mm_unpackhi_epi16(r[4], r[5]);
      const __m128i t6 = _mm_unpacklo_epi16(r[6], r[7]), t7 = _mm_unpackhi_epi16(r[6], r[7]);
      const __m128i u0 = _mm_unpacklo_epi32(t0, t2), u1 = _mm_unpackhi_epi32(t0, t2);
      const __m128i u2 = _mm_unpacklo_epi32(t1, t3), u3 = _mm_unpackhi_epi32(t1, t3);
      const __m128i u4 = _mm_unpacklo_epi32(t4, t6), u5 = _mm_unpackhi_epi32(t4, t6);
      const __m128i u6 = _mm_unpacklo_epi32(t5, t7), u7 = _mm_unpackhi_epi32(t5, t7);
      const __m128i px[8] = {_mm_unpacklo_epi64(u0, u4), _mm_unpackhi_epi64(u0, u4),
                             _mm_unpacklo_epi64(u1, u5), _mm_unpackhi_epi64(u1, u5),
                             _mm_unpacklo_epi64(u2, u6), _mm_unpackhi_epi64(u2, u6),
                             _mm_unpacklo_epi64(u3, u7), _mm_unpackhi_epi64(u3, u7)};
      for (int k = 0; k < 8; ++k) {
        _mm_storeu_si128(reinterpret_cast<__m128i*>(dst + static_cast<size_t>(x + k) * num_planes),
                         px[k]);
      }
    }
    return;
  }
#endif
  for (int x = 0; x < w; ++x) {
    std::uint16_t* d = dst + static_cast<size_t>(x) * num_planes;
    for (int j = 0; j < count; ++j) d[j] = rows[j * w + x];
  }
}

/// The window offsets a census descriptor compares with its centre (at most 64): every pixel of
/// the window for radius <= 3, every other pixel for larger radii.
std::vector<std::pair<int, int>> CensusOffsets(int r) {
  std::vector<std::pair<int, int>> offsets;
  const int step = r <= 3 ? 1 : 2;
  for (int dy = -r; dy <= r; dy += step) {
    for (int dx = -r; dx <= r; dx += step) {
      if (dx != 0 || dy != 0) offsets.emplace_back(dx, dy);
    }
  }
  return offsets;
}

/// Census descriptors of row y of an image given by its row pointers rows[dy + r] (dy in
/// [-r, r]), for x in [r, w - r). Built as two 32-bit halves (8 lanes per AVX2 operation);
/// `half` is scratch (2 w words).
HM_VECTOR_CLONES
void CensusRow(const float* const* rows, int w, int r, const std::pair<int, int>* offsets,
               int num_offsets, std::uint32_t* __restrict half, std::uint64_t* __restrict desc) {
  const float* __restrict centre = rows[r];
  std::uint32_t* __restrict lo = half;
  std::uint32_t* __restrict hi = half + w;
  for (int x = r; x < w - r; ++x) lo[x] = hi[x] = 0;
  for (int b = 0; b < num_offsets; ++b) {
    const float* __restrict row = rows[offsets[b].second + r] + offsets[b].first;
    std::uint32_t* __restrict word = b < 32 ? lo : hi;
    const int shift = b & 31;
    for (int x = r; x < w - r; ++x)
      word[x] |= static_cast<std::uint32_t>(row[x] < centre[x]) << shift;
  }
  for (int x = r; x < w - r; ++x) desc[x] = (std::uint64_t{hi[x]} << 32) | lo[x];
}

/// Census cost (normalised Hamming distance * 2, so that an uncorrelated match costs about 1 as
/// with ZNCC; -1 where the source does not see the centre) of one row.
HM_VECTOR_CLONES
void CensusCostRow(const std::uint64_t* __restrict desc, const std::uint64_t* __restrict ref,
                   const std::uint8_t* __restrict valid, int w, int r, float scale,
                   float* __restrict cost) {
  for (int x = 0; x < r; ++x) cost[x] = cost[w - 1 - x] = kNoMatchCost;
  for (int x = r; x < w - r; ++x) {
    // Population count by bit arithmetic (vectorises; the baseline has no popcnt instruction).
    std::uint64_t v = desc[x] ^ ref[x];
    v = v - ((v >> 1) & 0x5555555555555555ull);
    v = (v & 0x3333333333333333ull) + ((v >> 2) & 0x3333333333333333ull);
    v = (v + (v >> 4)) & 0x0f0f0f0f0f0f0f0full;
    v += v >> 8;
    v += v >> 16;
    v += v >> 32;
    const float c_val = static_cast<float>(v & 0x7f) * scale;
    cost[x] = valid[x] != 0 ? c_val : -1.0f;
  }
}

/// Combines the sources' costs of one row: the mean of the best k among the sources that see
/// the pixel (kNoMatchCost where none does). `scratch`: w floats.
HM_VECTOR_CLONES
void CombineRow(const float* __restrict costs, int s_count, int k_best, int w,
                float* __restrict scratch, float* __restrict out) {
  if (k_best >= s_count) {
    // Every source counts: the mean over those that see the pixel.
    float* __restrict count = scratch;
    for (int x = 0; x < w; ++x) out[x] = count[x] = 0.0f;
    for (int s = 0; s < s_count; ++s) {
      const float* __restrict c = costs + static_cast<size_t>(s) * w;
      for (int x = 0; x < w; ++x) {
        out[x] += c[x] >= 0.0f ? c[x] : 0.0f;
        count[x] += c[x] >= 0.0f ? 1.0f : 0.0f;
      }
    }
    for (int x = 0; x < w; ++x)
      out[x] = count[x] > 0.0f ? out[x] / std::max(count[x], 1.0f) : kNoMatchCost;
  } else if (k_best == 1) {
    // The best source alone: the minimum over those that see the pixel.
    constexpr float kUnseen = 1e9f;
    for (int x = 0; x < w; ++x) out[x] = kUnseen;
    for (int s = 0; s < s_count; ++s) {
      const float* __restrict c = costs + static_cast<size_t>(s) * w;
      for (int x = 0; x < w; ++x) out[x] = std::min(out[x], c[x] >= 0.0f ? c[x] : kUnseen);
    }
    for (int x = 0; x < w; ++x) out[x] = out[x] < kUnseen ? out[x] : kNoMatchCost;
  } else {
    for (int x = 0; x < w; ++x) {
      float best[8];
      int m = 0;
      for (int s = 0; s < s_count && s < 8; ++s) {
        const float c_val = costs[s * w + x];
        if (c_val < 0) continue;
        int k = m++;
        while (k > 0 && best[k - 1] > c_val) {
          best[k] = best[k - 1];
          --k;
        }
        best[k] = c_val;
      }
      float total = 0;
      const int used = std::min(m, k_best);
      for (int k = 0; k < used; ++k) total += best[k];
      out[x] = used > 0 ? total / static_cast<float>(used) : kNoMatchCost;
    }
  }
}

/// out = box sum over (2r + 1)^2 of `in` for pixels at least r from the border (others 0).
void BoxSum(const float* __restrict in, float* __restrict tmp, float* __restrict out, int w, int h,
            int r) {
  for (int y = r; y < h - r; ++y) {
    float* t = tmp + static_cast<size_t>(y) * w;
    const float* first = in + static_cast<size_t>(y - r) * w;
    for (int x = 0; x < w; ++x) t[x] = first[x];
    for (int dy = -r + 1; dy <= r; ++dy) {
      const float* row = in + static_cast<size_t>(y + dy) * w;
      for (int x = 0; x < w; ++x) t[x] += row[x];
    }
  }
  for (int y = 0; y < h; ++y) {
    float* o = out + static_cast<size_t>(y) * w;
    std::fill(o, o + w, 0.0f);
    if (y < r || y >= h - r) continue;
    const float* t = tmp + static_cast<size_t>(y) * w;
    for (int dx = -r; dx <= r; ++dx) {
      for (int x = r; x < w - r; ++x) o[x] += t[x + dx];
    }
  }
}

inline std::uint16_t Min16(std::uint16_t a, std::uint16_t b) { return a < b ? a : b; }

/// One step of a semi-global path on fixed-point costs: cur = c + min(prev, prev(d +- 1) + p1,
/// min(prev) + p2) - min(prev); agg (if not null) += cur. Returns min(cur).
HM_VECTOR_CLONES
std::uint16_t PathStep(const std::uint16_t* __restrict c, const std::uint16_t* __restrict prev,
                       std::uint16_t prev_min, std::uint16_t* __restrict cur,
                       std::uint16_t* __restrict agg, int n, std::uint16_t p1, std::uint16_t p2) {
  using U = std::uint16_t;
  const U jump = static_cast<U>(prev_min + p2);
  cur[0] =
      static_cast<U>(c[0] + Min16(Min16(prev[0], static_cast<U>(prev[1] + p1)), jump) - prev_min);
  for (int d = 1; d < n - 1; ++d) {
    const U step = static_cast<U>(Min16(prev[d - 1], prev[d + 1]) + p1);
    cur[d] = static_cast<U>(c[d] + Min16(Min16(prev[d], step), jump) - prev_min);
  }
  cur[n - 1] = static_cast<U>(
      c[n - 1] + Min16(Min16(prev[n - 1], static_cast<U>(prev[n - 2] + p1)), jump) - prev_min);
  U m = cur[0];
  for (int d = 1; d < n; ++d) m = Min16(m, cur[d]);
  if (agg != nullptr) {
    for (int d = 0; d < n; ++d) agg[d] = static_cast<U>(agg[d] + cur[d]);
  }
  return m;
}

}  // namespace

bool UsePortablePlaneSweepLoopsForTesting(bool portable) {
#ifdef HM_HAVE_AVX2_PATHS
  portable_only.store(portable);
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  (void)portable;
  return false;
#endif
}

struct PlaneSweepStereo::GroupScratch {
  // Per (plane in group j, source s): a ring of 2r + 2 warped rows with their validity, and the
  // column sums (ZNCC) over the window's rows.
  std::vector<float> ring;                 // [j][s][ring row][w]
  std::vector<std::uint8_t> valid;         // [j][s][ring row][w]
  std::vector<float> column_sums;          // [j][s][3][w]
  std::vector<float> source_cost;          // [s][w], the current row
  std::vector<float> plane_cost;           // [w]
  std::vector<std::uint16_t> group_rows;   // [j][w], the group's fixed-point costs of a row
  std::vector<std::uint64_t> census;       // [w]
  std::vector<std::uint32_t> census_half;  // [2][w]
  std::vector<float> box;                  // [3][w], ZNCC row sums
};

Status PlaneSweepOptions::Validate() const {
  if (num_planes < 3 || num_planes > 1024) {
    return InvalidArgumentError(
        fmt::format("plane_sweep.num_planes = {} must be in [3, 1024]", num_planes));
  }
  if (!(min_depth_m > 0) || !(max_depth_m > min_depth_m)) {
    return InvalidArgumentError(fmt::format(
        "plane_sweep depth range [{}, {}] m must satisfy 0 < min < max", min_depth_m, max_depth_m));
  }
  if (cost != "zncc" && cost != "census") {
    return InvalidArgumentError("plane_sweep.cost = '" + cost + "' must be zncc or census");
  }
  if (cost == "census" && window_radius_px > 7) {
    return InvalidArgumentError(
        fmt::format("plane_sweep.window_radius_px = {} must be at most 7 with the census cost",
                    window_radius_px));
  }
  if (margin_exclusion < 0 || margin_exclusion >= num_planes / 2) {
    return InvalidArgumentError(fmt::format(
        "plane_sweep.margin_exclusion = {} must be in [0, num_planes / 2)", margin_exclusion));
  }
  if (window_radius_px < 1 || window_radius_px > 10) {
    return InvalidArgumentError(
        fmt::format("plane_sweep.window_radius_px = {} must be in [1, 10]", window_radius_px));
  }
  if (best_k_sources < 1) {
    return InvalidArgumentError(
        fmt::format("plane_sweep.best_k_sources = {} must be >= 1", best_k_sources));
  }
  if (sgm_paths != 0 && sgm_paths != 4 && sgm_paths != 8) {
    return InvalidArgumentError(
        fmt::format("plane_sweep.sgm_paths = {} must be 0, 4 or 8", sgm_paths));
  }
  if (!(sgm_p1 >= 0) || !(sgm_p2 >= sgm_p1) || !(sgm_p2 <= 50)) {
    return InvalidArgumentError(fmt::format(
        "plane_sweep.sgm_p1 = {}, sgm_p2 = {}: need 0 <= p1 <= p2 <= 50", sgm_p1, sgm_p2));
  }
  if (!(max_matching_cost >= 0) || !(min_margin >= 0) || min_consistent_views < 0 ||
      !(consistency_max_cost >= 0 && consistency_max_cost <= 2.5) || !(min_texture_std >= 0)) {
    return InvalidArgumentError(fmt::format(
        "plane_sweep thresholds out of range: max_matching_cost {}, min_margin {}, "
        "min_consistent_views {}, consistency_max_cost {} (in [0, 2.5]), min_texture_std {}",
        max_matching_cost, min_margin, min_consistent_views, consistency_max_cost,
        min_texture_std));
  }
  return Status::Ok();
}

PlaneSweepStereo::PlaneSweepStereo(const PlaneSweepOptions& options, ThreadPool* pool)
    : options_(options), pool_(pool), census_offsets_(CensusOffsets(options.window_radius_px)) {
  HM_CHECK(options_.Validate().ok()) << options_.Validate().ToString();
}

PlaneSweepStereo::~PlaneSweepStereo() = default;

double PlaneSweepStereo::PlaneInverseDepth(double i) const {
  const double far = 1.0 / options_.max_depth_m, near = 1.0 / options_.min_depth_m;
  return far + i * (near - far) / (options_.num_planes - 1);
}

bool PlaneSweepStereo::ConsistencyChecked() const {
  // One source agreeing is implied when the cost is the best source's and the matching cost
  // bound is below the agreement bound (by more than the costs' quantisation): then the check
  // would keep every pixel the matching cost keeps, and its per-source costs are not stored.
  const bool implied = options_.min_consistent_views == 1 && options_.best_k_sources == 1 &&
                       options_.max_matching_cost + 0.02 <= options_.consistency_max_cost;
  return options_.min_consistent_views > 0 && !implied;
}

void PlaneSweepStereo::Resize(int width, int height, int num_sources) {
  const size_t n = static_cast<size_t>(width) * height, d = options_.num_planes;
  const int num_groups = (options_.num_planes + kGroupPlanes - 1) / kGroupPlanes;
  const bool consistency = ConsistencyChecked();
  if (width == width_ && height == height_ && num_sources == num_sources_ &&
      static_cast<int>(groups_.size()) == num_groups) {
    return;
  }
  width_ = width;
  height_ = height;
  num_sources_ = num_sources;
  const size_t w = width, ring_rows = 2 * options_.window_radius_px + 2;
  const size_t streams = static_cast<size_t>(kGroupPlanes) * num_sources;
  ref_mean_.assign(n, 0.0f);
  ref_inv_std_.assign(n, 0.0f);
  for (auto* v : {&ref_sq_, &ref_tmp_, &ref_sum_, &ref_sum_sq_}) v->assign(n, 0.0f);
  ref_census_.assign(options_.cost == "census" ? n : 0, 0);
  cost_.assign(n * d, 0);
  aggregated_.assign(options_.sgm_paths > 0 ? n * d : 0, 0);
  source_cost_.assign(consistency ? num_sources * n * d : 0, 0);
  path_prev_.assign(w * d, 0);
  path_cur_.assign(w * d, 0);
  path_min_.assign(w, 0);
  const bool diagonals = options_.sgm_paths == 8;
  diagonal_agg_.assign(diagonals ? n * d : 0, 0);
  diagonal_rows_.assign(diagonals ? 2 * 4 * w * d : 0, 0);
  diagonal_min_.assign(diagonals ? 2 * 4 * w : 0, 0);
  groups_.resize(num_groups);
  for (GroupScratch& g : groups_) {
    g.ring.assign(streams * ring_rows * w, 0.0f);
    g.valid.assign(streams * ring_rows * w, 0);
    g.column_sums.assign(streams * 3 * w, 0.0f);
    g.source_cost.assign(num_sources * w, 0.0f);
    g.plane_cost.assign(w, 0.0f);
    g.group_rows.assign(static_cast<size_t>(kGroupPlanes) * w, 0);
    g.census.assign(w, 0);
    g.census_half.assign(2 * w, 0);
    g.box.assign(3 * w, 0.0f);
  }
  a_.resize(num_sources);
  b_.resize(num_sources);
}

void PlaneSweepStereo::SweepGroup(int group, const StereoView& reference,
                                  std::span<const StereoView> sources) {
  GroupScratch& g = groups_[group];
  const int w = width_, h = height_, r = options_.window_radius_px;
  const int num_planes = options_.num_planes, s_count = static_cast<int>(sources.size());
  const float inv_area = 1.0f / static_cast<float>((2 * r + 1) * (2 * r + 1));
  const int k_best = std::min(options_.best_k_sources, s_count);
  const bool consistency = ConsistencyChecked();
  const bool census = options_.cost == "census";
  const int num_offsets = static_cast<int>(census_offsets_.size());
  const float census_scale = census ? 2.0f / static_cast<float>(num_offsets) : 0.0f;
  const size_t n = static_cast<size_t>(w) * h;
  const int first = group * kGroupPlanes, last = std::min(num_planes, first + kGroupPlanes);
  const int count = last - first, ring_rows = 2 * r + 2;
  const float* ref = reference.grey->data();
  auto ring_row = [&](int j, int s, int y) {
    return g.ring.data() + ((static_cast<size_t>(j) * s_count + s) * ring_rows + y % ring_rows) * w;
  };
  auto valid_row = [&](int j, int s, int y) {
    return g.valid.data() +
           ((static_cast<size_t>(j) * s_count + s) * ring_rows + y % ring_rows) * w;
  };
  auto sums = [&](int j, int s) {
    return g.column_sums.data() + (static_cast<size_t>(j) * s_count + s) * 3 * w;
  };
  // Per plane and source, the homography's row terms: source point = m x + (a y + c).
  auto warp = [&](int j, int s, int y) {
    const Eigen::Vector3f coef = coeffs_[first + j];
    // Source point = (a + b coef^T) (x, y, 1): linear in x along the row.
    const float yf = static_cast<float>(y);
    Eigen::Matrix3f a = a_[s];
    a.col(0) += coef.x() * b_[s];
    const Eigen::Vector3f c = a.col(2) + (coef.y() * yf + coef.z()) * b_[s];
#ifdef HM_HAVE_AVX2_PATHS
    if (HasAvx2Fma() && w >= 8) {
      WarpRowAvx2(sources[s].grey->data(), w, h, a(0, 0), a(1, 0), a(2, 0), a(0, 1) * yf + c.x(),
                  a(1, 1) * yf + c.y(), a(2, 1) * yf + c.z(), ring_row(j, s, y),
                  valid_row(j, s, y));
      return;
    }
#endif
    WarpRow(sources[s].grey->data(), w, h, a(0, 0), a(1, 0), a(2, 0), a(0, 1) * yf + c.x(),
            a(1, 1) * yf + c.y(), a(2, 1) * yf + c.z(), ring_row(j, s, y), valid_row(j, s, y), w);
  };
  // Rows without a full window: no match at any plane.
  auto write_row = [&](int y, int j, const float* row) {
    std::uint16_t* dst = cost_.data() + static_cast<size_t>(y) * w * num_planes + first + j;
    for (int x = 0; x < w; ++x) {
      dst[static_cast<size_t>(x) * num_planes] =
          static_cast<std::uint16_t>(row[x] * kCostScale + 0.5f);
    }
  };
  std::fill(g.plane_cost.begin(), g.plane_cost.end(), kNoMatchCost);
  for (int y = 0; y < h; ++y) {
    if (y >= r && y < h - r) continue;
    for (int j = 0; j < count; ++j) {
      write_row(y, j, g.plane_cost.data());
      if (consistency) {
        for (int s = 0; s < s_count; ++s) {
          std::uint8_t* q = source_cost_.data() +
                            (static_cast<size_t>(s) * num_planes + first + j) * n +
                            static_cast<size_t>(y) * w;
          std::fill(q, q + w, static_cast<std::uint8_t>(kNoMatchCost * kQuantScale));
        }
      }
    }
  }
  const float* row_ptrs[2 * 10 + 1];
  for (int y = r; y < h - r; ++y) {
    for (int j = 0; j < count; ++j) {
      for (int s = 0; s < s_count; ++s) {
        float* cost_row = g.source_cost.data() + static_cast<size_t>(s) * w;
        const std::uint8_t* centre_valid;
        if (y == r) {
          for (int yy = 0; yy <= 2 * r; ++yy) warp(j, s, yy);
        } else {
          warp(j, s, y + r);
        }
        centre_valid = valid_row(j, s, y);
        if (census) {
          for (int dy = -r; dy <= r; ++dy) row_ptrs[dy + r] = ring_row(j, s, y + dy);
          CensusRow(row_ptrs, w, r, census_offsets_.data(), num_offsets, g.census_half.data(),
                    g.census.data());
          CensusCostRow(g.census.data(), ref_census_.data() + static_cast<size_t>(y) * w,
                        centre_valid, w, r, census_scale, cost_row);
        } else {
          float* sw = sums(j, s);
          float* sww = sw + w;
          float* srw = sww + w;
          if (y == r) {
            std::fill(sw, sw + 3 * w, 0.0f);
            for (int yy = 0; yy <= 2 * r; ++yy) {
              UpdateColumnSums(ring_row(j, s, yy), ref + static_cast<size_t>(yy) * w, nullptr,
                               nullptr, w, sw, sww, srw);
            }
          } else {
            UpdateColumnSums(ring_row(j, s, y + r), ref + static_cast<size_t>(y + r) * w,
                             ring_row(j, s, y - r - 1), ref + static_cast<size_t>(y - r - 1) * w, w,
                             sw, sww, srw);
          }
#ifdef HM_HAVE_AVX2_PATHS
          if (HasAvx2Fma() && w - 2 * r >= 8) {
            ZnccRowAvx2(sw, sww, srw, ref_mean_.data() + static_cast<size_t>(y) * w,
                        ref_inv_std_.data() + static_cast<size_t>(y) * w, centre_valid, w, r,
                        inv_area, cost_row);
          } else
#endif
          {
            ZnccRow(sw, sww, srw, ref_mean_.data() + static_cast<size_t>(y) * w,
                    ref_inv_std_.data() + static_cast<size_t>(y) * w, centre_valid, w, r, inv_area,
                    g.box.data(), cost_row);
          }
        }
        if (consistency) {
          std::uint8_t* q = source_cost_.data() +
                            (static_cast<size_t>(s) * num_planes + first + j) * n +
                            static_cast<size_t>(y) * w;
          for (int x = 0; x < w; ++x) {
            const float c_val = std::min(cost_row[x] * kQuantScale, 254.0f);
            q[x] = cost_row[x] < 0 ? 255 : static_cast<std::uint8_t>(c_val);
          }
        }
      }
      CombineRow(g.source_cost.data(), s_count, k_best, w, g.box.data(), g.plane_cost.data());
      QuantiseRow(g.plane_cost.data(), w, g.group_rows.data() + static_cast<size_t>(j) * w);
    }
    WriteGroupRows(g.group_rows.data(), count, w, num_planes,
                   cost_.data() + static_cast<size_t>(y) * w * num_planes + first);
  }
}

void PlaneSweepStereo::Aggregate() {
  using Cost = std::uint16_t;
  const int w = width_, h = height_, d = options_.num_planes;
  const Cost p1 = static_cast<Cost>(std::lround(options_.sgm_p1 * kCostScale));
  const Cost p2 = static_cast<Cost>(std::lround(options_.sgm_p2 * kCostScale));
  auto parallel = [this](int count, const std::function<void(int, int)>& body) {
    if (pool_ != nullptr) {
      pool_->ParallelFor(count, body);
    } else {
      body(0, count);
    }
  };
  // Horizontal paths, one row per task: left to right writes, right to left adds.
  parallel(h, [&](int y0, int y1) {
    Cost prev_buf[1024], cur_buf[1024];
    for (int y = y0; y < y1; ++y) {
      for (int dir = 0; dir < 2; ++dir) {
        Cost* prev = prev_buf;
        Cost* cur = cur_buf;
        const int x_start = dir == 0 ? 0 : w - 1, step = dir == 0 ? 1 : -1;
        size_t p = (static_cast<size_t>(y) * w + x_start) * d;
        const Cost* c = cost_.data() + p;
        std::copy(c, c + d, prev);
        Cost prev_min = *std::min_element(prev, prev + d);
        Cost* agg = aggregated_.data() + p;
        for (int k = 0; k < d; ++k)
          agg[k] = static_cast<Cost>(dir == 0 ? prev[k] : agg[k] + prev[k]);
        for (int x = x_start + step; x >= 0 && x < w; x += step) {
          p = (static_cast<size_t>(y) * w + x) * d;
          agg = aggregated_.data() + p;
          if (dir == 0) std::fill(agg, agg + d, Cost{0});
          prev_min = PathStep(cost_.data() + p, prev, prev_min, cur, agg, d, p1, p2);
          std::swap(prev, cur);
        }
      }
    }
  });
  // Vertical paths, column bands per task, top to bottom then bottom to top.
  const int band = 8, bands = (w + band - 1) / band;
  parallel(bands, [&](int b0, int b1) {
    Cost* mins = path_min_.data();
    for (int dir = 0; dir < 2; ++dir) {
      const int x0 = b0 * band, x1 = std::min(w, b1 * band);
      const int y_start = dir == 0 ? 0 : h - 1, step = dir == 0 ? 1 : -1;
      Cost* prev_row = path_prev_.data();
      Cost* cur_row = path_cur_.data();
      for (int x = x0; x < x1; ++x) {
        const size_t p = (static_cast<size_t>(y_start) * w + x) * d;
        Cost* prev = prev_row + static_cast<size_t>(x) * d;
        std::copy(cost_.data() + p, cost_.data() + p + d, prev);
        mins[x] = *std::min_element(prev, prev + d);
        for (int k = 0; k < d; ++k)
          aggregated_[p + k] = static_cast<Cost>(aggregated_[p + k] + prev[k]);
      }
      for (int y = y_start + step; y >= 0 && y < h; y += step) {
        for (int x = x0; x < x1; ++x) {
          const size_t p = (static_cast<size_t>(y) * w + x) * d;
          Cost* prev = prev_row + static_cast<size_t>(x) * d;
          Cost* cur = cur_row + static_cast<size_t>(x) * d;
          mins[x] =
              PathStep(cost_.data() + p, prev, mins[x], cur, aggregated_.data() + p, d, p1, p2);
          std::copy(cur, cur + d, prev);
        }
      }
    }
  });
  if (options_.sgm_paths < 8) return;
  // Diagonal paths: the downward pair (from the upper left and the upper right) adds into the
  // volume, the upward pair, on the other thread, fills its own; then the two are summed.
  auto diagonal_pass = [&](int dir, Cost* out, bool add, Cost* prev_rows, Cost* cur_rows,
                           Cost* mins) {
    // Row buffers: [path 0 = from x - 1, path 1 = from x + 1][x][plane]; mins likewise.
    const size_t row = static_cast<size_t>(w) * d;
    const int y_start = dir > 0 ? 0 : h - 1;
    for (int y = y_start; y >= 0 && y < h; y += dir) {
      const bool first = y == y_start;
      for (int path = 0; path < 2; ++path) {
        const int from = path == 0 ? -1 : 1;
        Cost* prev = prev_rows + path * row;
        Cost* cur = cur_rows + path * row;
        Cost* prev_min = mins + path * 2 * w;
        Cost* cur_min = prev_min + w;
        for (int x = 0; x < w; ++x) {
          const size_t p = (static_cast<size_t>(y) * w + x) * d;
          const Cost* c = cost_.data() + p;
          Cost* agg = out + p;
          Cost* cx = cur + static_cast<size_t>(x) * d;
          const int xp = x + from;
          if (first || xp < 0 || xp >= w) {
            std::copy(c, c + d, cx);
            cur_min[x] = *std::min_element(cx, cx + d);
            if (add || path == 1) {
              for (int k = 0; k < d; ++k) agg[k] = static_cast<Cost>(agg[k] + cx[k]);
            } else {
              std::copy(cx, cx + d, agg);
            }
          } else {
            if (!add && path == 0) std::fill(agg, agg + d, Cost{0});
            cur_min[x] =
                PathStep(c, prev + static_cast<size_t>(xp) * d, prev_min[xp], cx, agg, d, p1, p2);
          }
        }
        std::swap_ranges(cur, cur + row, prev);
        std::copy(cur_min, cur_min + w, prev_min);
      }
    }
  };
  const size_t row = static_cast<size_t>(w) * d;
  auto pass = [&](int t0, int t1) {
    for (int t = t0; t < t1; ++t) {
      Cost* rows = diagonal_rows_.data() + static_cast<size_t>(t) * 4 * row;
      Cost* mins = diagonal_min_.data() + static_cast<size_t>(t) * 4 * w;
      if (t == 0) {
        diagonal_pass(1, aggregated_.data(), true, rows, rows + 2 * row, mins);
      } else {
        diagonal_pass(-1, diagonal_agg_.data(), false, rows, rows + 2 * row, mins);
      }
    }
  };
  parallel(2, pass);
  parallel(h, [&](int y0, int y1) {
    const size_t b = static_cast<size_t>(y0) * row, e = static_cast<size_t>(y1) * row;
    for (size_t i = b; i < e; ++i)
      aggregated_[i] = static_cast<Cost>(aggregated_[i] + diagonal_agg_[i]);
  });
}

void PlaneSweepStereo::SelectDepth(int y_begin, int y_end, int num_sources, DepthImage* depth,
                                   Image<float>* confidence) const {
  const int w = width_, h = height_, d = options_.num_planes, r = options_.window_radius_px;
  const size_t n = static_cast<size_t>(w) * h;
  const std::uint16_t* volume = options_.sgm_paths > 0 ? aggregated_.data() : cost_.data();
  const float margin_scale =
      1.0f / (static_cast<float>(std::max(options_.sgm_paths, 1)) * kCostScale);
  const int need_views =
      ConsistencyChecked() ? std::min(options_.min_consistent_views, num_sources) : 0;
  const int q_max = static_cast<int>(options_.consistency_max_cost * kQuantScale);
  const int exclusion = options_.margin_exclusion > 0 ? options_.margin_exclusion : (d + 63) / 64;
  const float min_inv_std = options_.min_texture_std > 0
                                ? 1.0f / static_cast<float>(options_.min_texture_std)
                                : std::numeric_limits<float>::infinity();
  for (int y = y_begin; y < y_end; ++y) {
    for (int x = 0; x < w; ++x) {
      (*depth)(x, y) = 0.0f;
      (*confidence)(x, y) = 0.0f;
      if (x < r || y < r || x >= w - r || y >= h - r) continue;
      const size_t i = static_cast<size_t>(y) * w + x;
      if (!(ref_inv_std_[i] <= min_inv_std)) continue;  // textureless
      const std::uint16_t* a = volume + i * d;
      int best = 0;
      for (int k = 1; k < d; ++k)
        if (a[k] < a[best]) best = k;
      if (best == 0 || best == d - 1) continue;  // at the end of the range: unreliable
      int second = std::numeric_limits<int>::max();
      for (int k = 0; k < d; ++k)
        if (std::abs(k - best) > exclusion) second = std::min<int>(second, a[k]);
      const float margin = static_cast<float>(second - a[best]) * margin_scale;
      const float match = static_cast<float>(cost_[i * d + best]) / kCostScale;
      if (margin < options_.min_margin || match > options_.max_matching_cost) continue;
      if (need_views > 0) {
        int agree = 0;
        for (int s = 0; s < num_sources; ++s)
          agree += source_cost_[(static_cast<size_t>(s) * d + best) * n + i] <= q_max;
        if (agree < need_views) continue;
      }
      double offset = 0;
      if (options_.subpixel) {
        const double denom = static_cast<double>(a[best - 1]) - 2.0 * a[best] + a[best + 1];
        if (denom > 1e-9)
          offset =
              std::clamp(0.5 * (static_cast<double>(a[best - 1]) - a[best + 1]) / denom, -0.5, 0.5);
      }
      {
        const Eigen::Vector3f lo = coeffs_[best], hi = coeffs_[offset >= 0 ? best + 1 : best - 1];
        const Eigen::Vector3f cf = lo + static_cast<float>(std::abs(offset)) * (hi - lo);
        const float rho = cf.x() * x + cf.y() * y + cf.z();
        if (!(rho > 0.1f && rho < 10.0f)) continue;
        (*depth)(x, y) = 1.0f / rho;
      }
      (*confidence)(x, y) = std::clamp(1.0f - match, 0.0f, 1.0f);
    }
  }
}

Status PlaneSweepStereo::Compute(const StereoView& reference, std::span<const StereoView> sources,
                                 DepthImage* depth, Image<float>* confidence) {
  if (reference.grey == nullptr || reference.grey->empty()) {
    return InvalidArgumentError("plane sweep: empty reference image");
  }
  if (sources.empty()) return InvalidArgumentError("plane sweep: no source views");
  if (sources.size() > 8) {
    return InvalidArgumentError(
        fmt::format("plane sweep: {} source views, at most 8 are supported", sources.size()));
  }
  const int w = reference.grey->width(), h = reference.grey->height();
  const int r = options_.window_radius_px;
  if (w < 2 * r + 3 || h < 2 * r + 3) {
    return InvalidArgumentError(fmt::format("plane sweep: image {}x{} is too small", w, h));
  }
  if (reference.camera.width != w || reference.camera.height != h) {
    return InvalidArgumentError(
        fmt::format("plane sweep: reference camera {} does not match its "
                    "{}x{} image",
                    reference.camera.ToString(), w, h));
  }
  for (size_t s = 0; s < sources.size(); ++s) {
    const StereoView& v = sources[s];
    if (v.grey == nullptr || v.grey->width() != w || v.grey->height() != h || v.camera.width != w ||
        v.camera.height != h) {
      return InvalidArgumentError(fmt::format(
          "plane sweep: source {} must be a {}x{} image with a camera of that size", s, w, h));
    }
  }
  const int s_count = static_cast<int>(sources.size());
  Resize(w, h, s_count);
  if (depth->width() != w || depth->height() != h) *depth = DepthImage(w, h);
  if (confidence->width() != w || confidence->height() != h) *confidence = Image<float>(w, h);

  // Homographies: a source pixel is A (x, y, 1) + rho b (homogeneous) for inverse depth rho.
  const Eigen::Matrix3d k_ref_inv = reference.camera.K().inverse();
  for (int s = 0; s < s_count; ++s) {
    const Rigid3d source_from_ref =
        sources[s].world_from_camera.Inverse() * reference.world_from_camera;
    const Eigen::Matrix3d k = sources[s].camera.K();
    a_[s] = (k * source_from_ref.RotationMatrix() * k_ref_inv).cast<float>();
    b_[s] = (k * source_from_ref.translation()).cast<float>();
  }
  coeffs_.resize(options_.num_planes);
  if (family_.has_value()) {
    // Plane up . X_world = height: in the reference camera n . X = height - up . centre, so
    // the inverse depth along pixel (x, y) is (K^-T n) . (x, y, 1) / (height - up . centre).
    const Eigen::Vector3d up = family_->up.normalized();
    const Eigen::Vector3d n_c = reference.world_from_camera.RotationMatrix().transpose() * up;
    const double cz = up.dot(reference.world_from_camera.translation());
    const Eigen::Vector3d kn = k_ref_inv.transpose() * n_c;
    for (int k = 0; k < options_.num_planes; ++k) {
      const double hgt = family_->min_height_m + (family_->max_height_m - family_->min_height_m) *
                                                     k / (options_.num_planes - 1);
      const double d = hgt - cz;
      coeffs_[k] = (std::abs(d) > 1e-3 ? kn / d : Eigen::Vector3d(0, 0, -1)).cast<float>();
    }
  } else {
    for (int k = 0; k < options_.num_planes; ++k)
      coeffs_[k] = Eigen::Vector3f(0, 0, static_cast<float>(PlaneInverseDepth(k)));
  }
  // Reference window statistics (and census descriptors).
  {
    const size_t n = static_cast<size_t>(w) * h;
    const float* ref = reference.grey->data();
    for (size_t i = 0; i < n; ++i) ref_sq_[i] = ref[i] * ref[i];
    BoxSum(ref, ref_tmp_.data(), ref_sum_.data(), w, h, r);
    BoxSum(ref_sq_.data(), ref_tmp_.data(), ref_sum_sq_.data(), w, h, r);
    const float inv_area = 1.0f / static_cast<float>((2 * r + 1) * (2 * r + 1));
    for (size_t i = 0; i < n; ++i) {
      const float m = ref_sum_[i] * inv_area;
      const float var = std::max(ref_sum_sq_[i] * inv_area - m * m, 0.0f);
      ref_mean_[i] = m;
      ref_inv_std_[i] = 1.0f / std::sqrt(var + 1.0f);
    }
    if (options_.cost == "census") {
      const float* rows[2 * 10 + 1];
      std::vector<std::uint32_t>& half = groups_[0].census_half;
      for (int y = r; y < h - r; ++y) {
        for (int dy = -r; dy <= r; ++dy) rows[dy + r] = reference.grey->Row(y + dy);
        CensusRow(rows, w, r, census_offsets_.data(), static_cast<int>(census_offsets_.size()),
                  half.data(), ref_census_.data() + static_cast<size_t>(y) * w);
      }
    }
  }
  const int num_groups = static_cast<int>(groups_.size());
  auto sweep = [&](int g0, int g1) {
    for (int g = g0; g < g1; ++g) SweepGroup(g, reference, sources);
  };
  if (pool_ != nullptr) {
    pool_->ParallelFor(num_groups, sweep);
  } else {
    sweep(0, num_groups);
  }
  if (options_.sgm_paths > 0) Aggregate();
  auto select = [&](int y0, int y1) { SelectDepth(y0, y1, s_count, depth, confidence); };
  if (pool_ != nullptr) {
    pool_->ParallelFor(h, select);
  } else {
    select(0, h);
  }
  return Status::Ok();
}

}  // namespace hybridmap
