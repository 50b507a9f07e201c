#pragma once
// The contacts of a block of the pair loop: the indices k < m of the pairs whose stiffness
// pk[k] is not zero, in order. The scatter takes only these (kernels/forces.cpp): a pair apart
// adds ±0 to each sum, which changes no sum started at +0.
//
// Three forms, the same indices: a branch-free loop (any build), and vector forms for AVX2 and
// AVX-512, each compiled for its instruction set (and POPCNT) by a target attribute, so that
// the tests run every form this CPU has whatever the build's flags. The loop's count is a
// chain that GCC 12 does not vectorise: alone it cost a packing of equal spheres 1.02× the
// time of scattering every pair, where the AVX-512 form gave 0.92× (bench/README.md, session
// 31); in an AVX2 build the AVX2 form took packings to 0.93× the loop's time (session 32).
// Every form writes only out[0, m).
#include <cstddef>
#include <cstdint>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define RESOS_X86_COMPACTION 1
#endif

namespace resos::kernels {

// Pairs [k, m) appended at `count`, one at a time without a branch; returns the new count.
inline std::size_t compact_tail(const double* pk, std::size_t k, std::size_t m, std::uint32_t* out, std::size_t count) {
  for (; k < m; ++k) {
    out[count] = static_cast<std::uint32_t>(k);
    count += static_cast<std::size_t>(pk[k] != 0.0);
  }
  return count;
}

inline std::size_t compact_contacts_scalar(const double* pk, std::size_t m, std::uint32_t* out) {
  return compact_tail(pk, 0, m, out, 0);
}

#if defined(RESOS_X86_COMPACTION)

// For each 4-bit mask of contacts among four lanes: the set lanes' positions, first lanes first.
struct alignas(16) LaneList {
  std::uint32_t lane[4];
};
inline constexpr LaneList kLanesOfMask[16] = {
    {{0, 0, 0, 0}}, {{0, 0, 0, 0}}, {{1, 0, 0, 0}}, {{0, 1, 0, 0}},
    {{2, 0, 0, 0}}, {{0, 2, 0, 0}}, {{1, 2, 0, 0}}, {{0, 1, 2, 0}},
    {{3, 0, 0, 0}}, {{0, 3, 0, 0}}, {{1, 3, 0, 0}}, {{0, 1, 3, 0}},
    {{2, 3, 0, 0}}, {{0, 2, 3, 0}}, {{1, 2, 3, 0}}, {{0, 1, 2, 3}}};

// Four lanes at a time: their mask picks the contacts' positions from kLanesOfMask, which are
// added to the first lane's index and stored at the count (one 16-byte store, the unused lanes
// overwritten by the next).
[[gnu::target("avx2,popcnt")]] inline std::size_t compact_contacts_avx2(const double* pk, std::size_t m, std::uint32_t* out) {
  std::size_t count = 0, k = 0;
  const __m256d zero = _mm256_setzero_pd();
  __m128i index = _mm_setzero_si128();
  const __m128i step = _mm_set1_epi32(4);
  for (; k + 4 <= m; k += 4) {
    const int hit = _mm256_movemask_pd(_mm256_cmp_pd(_mm256_loadu_pd(pk + k), zero, _CMP_NEQ_UQ));
    const __m128i lanes = _mm_load_si128(reinterpret_cast<const __m128i*>(kLanesOfMask[hit].lane));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + count), _mm_add_epi32(index, lanes));
    count += static_cast<std::size_t>(__builtin_popcount(static_cast<unsigned>(hit)));
    index = _mm_add_epi32(index, step);
  }
  return compact_tail(pk, k, m, out, count);
}

// Eight lanes at a time: their mask compresses the lanes' indices into the first lanes
// (vpcompressd), stored at the count.
[[gnu::target("avx512f,avx512vl,popcnt")]] inline std::size_t compact_contacts_avx512(const double* pk, std::size_t m, std::uint32_t* out) {
  std::size_t count = 0, k = 0;
  const __m256i step = _mm256_set1_epi32(8);
  __m256i index = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  for (; k + 8 <= m; k += 8) {
    const __mmask8 hit = _mm512_cmp_pd_mask(_mm512_loadu_pd(pk + k), _mm512_setzero_pd(), _CMP_NEQ_UQ);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + count), _mm256_maskz_compress_epi32(hit, index));
    count += static_cast<std::size_t>(__builtin_popcount(hit));
    index = _mm256_add_epi32(index, step);
  }
  return compact_tail(pk, k, m, out, count);
}

#endif

// The form this build's instruction set allows (the one the pair loop inlines).
inline std::size_t compact_contacts(const double* pk, std::size_t m, std::uint32_t* out) {
#if defined(__AVX512F__) && defined(__AVX512VL__)
  return compact_contacts_avx512(pk, m, out);
#elif defined(__AVX2__)
  return compact_contacts_avx2(pk, m, out);
#else
  return compact_contacts_scalar(pk, m, out);
#endif
}

}  // namespace resos::kernels
