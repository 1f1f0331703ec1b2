// The body of the fused DLT-SII kernel (dlt_sii_kernel.h), compiled once per instruction set:
// dlt_sii_kernel.cpp (portable) and dlt_sii_kernel_avx2.cpp each define MVPOSE_KERNEL_ENTRIES, the
// name of their table of entry points, and include this file. Everything else here has internal
// linkage, so the copies do not meet.

#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

#include "geometry/dlt_sii_kernel.h"

#ifndef MVPOSE_KERNEL_ENTRIES
#error "define MVPOSE_KERNEL_ENTRIES before including dlt_sii_kernel_impl.h"
#endif

// The kernel is thousands of tiny operations on packs: each must be inlined into its caller
// (left to itself GCC keeps dot products and crosses as calls that pass packs through memory).
#if defined(__GNUC__)
#define MVPOSE_INLINE inline __attribute__((always_inline))
#else
#define MVPOSE_INLINE inline
#endif

namespace mvpose::geometry::kernel {
namespace {

// A pack of W points solved side by side: every scalar of one point's problem becomes W
// scalars, every operation a loop over them that the compiler turns into SIMD instructions, and
// every branch on a point's data a select. With W = 1 the same code solves one point (the tail
// of a range).
// Packs of float or double one SIMD register wide (32 bytes, or 64 in the AVX-512 build) have a
// native version below, and packs two registers wide a paired one: two native halves, so that
// every step of the solve issues two independent instructions. The solve is a chain of dependent
// divisions and square roots (the Cholesky factor, the normalisations): one register's chain leaves
// the arithmetic units idle much of the time, two fill more of them.
enum PackKind { kLoopPack, kNativePack, kPairedPack };
// Bytes of the widest SIMD register this build of the kernel uses.
#if defined(__AVX512F__)
constexpr size_t kRegisterBytes = 64;
#else
constexpr size_t kRegisterBytes = 32;
#endif
template <typename T, int W>
constexpr PackKind kPackKind =
#if defined(__GNUC__) && defined(__SSE2__)
    !(std::is_same_v<T, float> || std::is_same_v<T, double>) ? kLoopPack
    : W * sizeof(T) == 32 || W * sizeof(T) == kRegisterBytes ? kNativePack
    : W * sizeof(T) == 2 * kRegisterBytes                    ? kPairedPack
                                                             : kLoopPack;
#else
    kLoopPack;
#endif

template <typename T, int W, PackKind Kind = kPackKind<T, W>>
struct Mask {
  // Integers as wide as T (0 or 1), not bools: a select then compiles to one blend per register.
  using Bits = std::conditional_t<sizeof(T) == 4, int32_t, int64_t>;
  Bits v[W];
  Mask() = default;
  Mask(bool x) {  // NOLINT: implicit, a constant broadcast to every lane
    for (int l = 0; l < W; ++l) v[l] = x;
  }
  MVPOSE_INLINE friend Mask operator&(Mask a, const Mask& b) {
    for (int l = 0; l < W; ++l) a.v[l] &= b.v[l];
    return a;
  }
  MVPOSE_INLINE friend Mask operator|(Mask a, const Mask& b) {
    for (int l = 0; l < W; ++l) a.v[l] |= b.v[l];
    return a;
  }
  MVPOSE_INLINE friend Mask operator!(Mask a) {
    for (int l = 0; l < W; ++l) a.v[l] ^= 1;
    return a;
  }
};

template <typename T, int W, PackKind Kind = kPackKind<T, W>>
struct Lanes {
  T v[W];
  Lanes() = default;
  // A constant broadcast to every lane.
  template <typename U,
            typename = std::enable_if_t<std::is_arithmetic_v<U> || std::is_same_v<U, T>>>
  Lanes(U x) {  // NOLINT: implicit, so that constants read as numbers
    for (int l = 0; l < W; ++l) v[l] = T(x);
  }
  MVPOSE_INLINE Lanes& operator+=(const Lanes& b) {
    for (int l = 0; l < W; ++l) v[l] += b.v[l];
    return *this;
  }
  MVPOSE_INLINE Lanes& operator-=(const Lanes& b) {
    for (int l = 0; l < W; ++l) v[l] -= b.v[l];
    return *this;
  }
  MVPOSE_INLINE friend Lanes operator+(Lanes a, const Lanes& b) { return a += b; }
  MVPOSE_INLINE friend Lanes operator-(Lanes a, const Lanes& b) { return a -= b; }
  MVPOSE_INLINE friend Lanes operator*(Lanes a, const Lanes& b) {
    for (int l = 0; l < W; ++l) a.v[l] *= b.v[l];
    return a;
  }
  MVPOSE_INLINE friend Lanes operator/(Lanes a, const Lanes& b) {
    for (int l = 0; l < W; ++l) a.v[l] /= b.v[l];
    return a;
  }
  MVPOSE_INLINE friend Lanes operator-(Lanes a) {
    for (int l = 0; l < W; ++l) a.v[l] = -a.v[l];
    return a;
  }
  // Comparisons are false for NaN, as torch's are.
  MVPOSE_INLINE friend Mask<T, W> operator>(const Lanes& a, const Lanes& b) {
    Mask<T, W> m;
    for (int l = 0; l < W; ++l) m.v[l] = a.v[l] > b.v[l];
    return m;
  }
  MVPOSE_INLINE friend Mask<T, W> operator<(const Lanes& a, const Lanes& b) { return b > a; }
  MVPOSE_INLINE friend Lanes sqrt(Lanes a) {
    using std::sqrt;  // and the counting type's own
    for (int l = 0; l < W; ++l) a.v[l] = sqrt(a.v[l]);
    return a;
  }
  MVPOSE_INLINE friend Lanes rsqrt(Lanes a) {
    using std::sqrt;
    for (int l = 0; l < W; ++l) a.v[l] = T(1.0) / sqrt(a.v[l]);
    return a;
  }
  MVPOSE_INLINE friend Lanes abs(Lanes a) {
    using std::abs;
    for (int l = 0; l < W; ++l) a.v[l] = abs(a.v[l]);
    return a;
  }
  /// max(a, floor) lane by lane, as torch's clamp_min.
  MVPOSE_INLINE friend Lanes clamp_min(Lanes a, const Lanes& floor) {
    for (int l = 0; l < W; ++l) a.v[l] = a.v[l] < floor.v[l] ? floor.v[l] : a.v[l];
    return a;
  }
  MVPOSE_INLINE friend Lanes select(const Mask<T, W>& m, const Lanes& a, Lanes b) {
    for (int l = 0; l < W; ++l) b.v[l] = m.v[l] ? a.v[l] : b.v[l];
    return b;
  }
};

#if defined(__GNUC__) && defined(__SSE2__)
// Packs one register wide (register_width below) as the compiler's own vector types: each
// operation is then one SIMD instruction (two where only SSE is enabled), whatever the optimiser
// would make of the loops over lanes above. The same IEEE operations on each lane: the same bits.
template <typename T, int W>
struct NativeVectors {
  using Bits = typename Mask<T, W, kLoopPack>::Bits;
  typedef T Values __attribute__((vector_size(W * sizeof(T))));
  typedef Bits Masks __attribute__((vector_size(W * sizeof(T))));
};

template <typename T, int W>
struct Mask<T, W, kNativePack> {
  using Bits = typename Mask<T, W, kLoopPack>::Bits;
  using Masks = typename NativeVectors<T, W>::Masks;
  Masks v;  // 0 or -1 (every bit set) per lane, as vector comparisons give
  Mask() = default;
  Mask(bool x) : v(Masks{} - Bits(x)) {}  // NOLINT: implicit, a constant broadcast to every lane
  explicit Mask(Masks m) : v(m) {}
  MVPOSE_INLINE friend Mask operator&(Mask a, const Mask& b) { return Mask(a.v & b.v); }
  MVPOSE_INLINE friend Mask operator|(Mask a, const Mask& b) { return Mask(a.v | b.v); }
  MVPOSE_INLINE friend Mask operator!(Mask a) { return Mask(~a.v); }
};

template <typename T, int W>
struct Lanes<T, W, kNativePack> {
  using Values = typename NativeVectors<T, W>::Values;
  using Masks = typename NativeVectors<T, W>::Masks;
  Values v;
  Lanes() = default;
  template <typename U, typename = std::enable_if_t<std::is_arithmetic_v<U>>>
  Lanes(U x) : v(Values{} + T(x)) {}  // NOLINT: implicit, so that constants read as numbers
  explicit Lanes(Values x) : v(x) {}
  MVPOSE_INLINE Lanes& operator+=(const Lanes& b) {
    v += b.v;
    return *this;
  }
  MVPOSE_INLINE Lanes& operator-=(const Lanes& b) {
    v -= b.v;
    return *this;
  }
  MVPOSE_INLINE friend Lanes operator+(Lanes a, const Lanes& b) { return Lanes(a.v + b.v); }
  MVPOSE_INLINE friend Lanes operator-(Lanes a, const Lanes& b) { return Lanes(a.v - b.v); }
  MVPOSE_INLINE friend Lanes operator*(Lanes a, const Lanes& b) { return Lanes(a.v * b.v); }
  MVPOSE_INLINE friend Lanes operator/(Lanes a, const Lanes& b) { return Lanes(a.v / b.v); }
  MVPOSE_INLINE friend Lanes operator-(Lanes a) { return Lanes(-a.v); }
  MVPOSE_INLINE friend Mask<T, W> operator>(const Lanes& a, const Lanes& b) {
    return Mask<T, W>(Masks(a.v > b.v));
  }
  MVPOSE_INLINE friend Mask<T, W> operator<(const Lanes& a, const Lanes& b) { return b > a; }
  MVPOSE_INLINE friend Lanes sqrt(Lanes a) {
    for (int l = 0; l < W; ++l) a.v[l] = std::sqrt(a.v[l]);
    return a;
  }
  MVPOSE_INLINE friend Lanes rsqrt(Lanes a) { return Lanes(T(1.0) / sqrt(a).v); }
  MVPOSE_INLINE friend Lanes abs(Lanes a) {
    // The sign bit cleared, as std::abs does (NaN stays NaN).
    constexpr auto kMagnitude = std::numeric_limits<typename Mask<T, W>::Bits>::max();
    return Lanes(reinterpret_cast<Values>(reinterpret_cast<Masks>(a.v) & kMagnitude));
  }
  MVPOSE_INLINE friend Lanes clamp_min(Lanes a, const Lanes& floor) {
    return Lanes(a.v < floor.v ? floor.v : a.v);
  }
  MVPOSE_INLINE friend Lanes select(const Mask<T, W>& m, const Lanes& a, Lanes b) {
    return Lanes(m.v ? a.v : b.v);
  }
};

// Two native packs side by side (the compiler's own 64-byte vectors compile to far slower code).
template <typename T, int W>
struct Mask<T, W, kPairedPack> {
  using Half = Mask<T, W / 2>;
  Half low, high;
  Mask() = default;
  Mask(bool x) : low(x), high(x) {}  // NOLINT: implicit, a constant broadcast to every lane
  Mask(const Half& l, const Half& h) : low(l), high(h) {}
  MVPOSE_INLINE friend Mask operator&(const Mask& a, const Mask& b) {
    return {a.low & b.low, a.high & b.high};
  }
  MVPOSE_INLINE friend Mask operator|(const Mask& a, const Mask& b) {
    return {a.low | b.low, a.high | b.high};
  }
  MVPOSE_INLINE friend Mask operator!(const Mask& a) { return {!a.low, !a.high}; }
};

template <typename T, int W>
struct Lanes<T, W, kPairedPack> {
  using Half = Lanes<T, W / 2>;
  Half low, high;
  Lanes() = default;
  template <typename U, typename = std::enable_if_t<std::is_arithmetic_v<U>>>
  Lanes(U x) : low(x), high(x) {}  // NOLINT: implicit, so that constants read as numbers
  Lanes(const Half& l, const Half& h) : low(l), high(h) {}
  MVPOSE_INLINE Lanes& operator+=(const Lanes& b) {
    low += b.low;
    high += b.high;
    return *this;
  }
  MVPOSE_INLINE Lanes& operator-=(const Lanes& b) {
    low -= b.low;
    high -= b.high;
    return *this;
  }
  MVPOSE_INLINE friend Lanes operator+(const Lanes& a, const Lanes& b) {
    return {a.low + b.low, a.high + b.high};
  }
  MVPOSE_INLINE friend Lanes operator-(const Lanes& a, const Lanes& b) {
    return {a.low - b.low, a.high - b.high};
  }
  MVPOSE_INLINE friend Lanes operator*(const Lanes& a, const Lanes& b) {
    return {a.low * b.low, a.high * b.high};
  }
  MVPOSE_INLINE friend Lanes operator/(const Lanes& a, const Lanes& b) {
    return {a.low / b.low, a.high / b.high};
  }
  MVPOSE_INLINE friend Lanes operator-(const Lanes& a) { return {-a.low, -a.high}; }
  MVPOSE_INLINE friend Mask<T, W> operator>(const Lanes& a, const Lanes& b) {
    return {a.low > b.low, a.high > b.high};
  }
  MVPOSE_INLINE friend Mask<T, W> operator<(const Lanes& a, const Lanes& b) { return b > a; }
  MVPOSE_INLINE friend Lanes sqrt(const Lanes& a) { return {sqrt(a.low), sqrt(a.high)}; }
  MVPOSE_INLINE friend Lanes rsqrt(const Lanes& a) { return {rsqrt(a.low), rsqrt(a.high)}; }
  MVPOSE_INLINE friend Lanes abs(const Lanes& a) { return {abs(a.low), abs(a.high)}; }
  MVPOSE_INLINE friend Lanes clamp_min(const Lanes& a, const Lanes& floor) {
    return {clamp_min(a.low, floor.low), clamp_min(a.high, floor.high)};
  }
  MVPOSE_INLINE friend Lanes select(const Mask<T, W>& m, const Lanes& a, const Lanes& b) {
    return {select(m.low, a.low, b.low), select(m.high, a.high, b.high)};
  }
};
#endif

// Lane l of a pack or mask of any kind: loads, stores and tests go lane by lane.
template <typename T, int W, PackKind Kind>
MVPOSE_INLINE T get_lane(const Lanes<T, W, Kind>& x, int l) {
  if constexpr (Kind == kPairedPack)
    return l < W / 2 ? get_lane(x.low, l) : get_lane(x.high, l - W / 2);
  else
    return x.v[l];
}
template <typename T, int W, PackKind Kind>
MVPOSE_INLINE void set_lane(Lanes<T, W, Kind>& x, int l, T value) {
  if constexpr (Kind == kPairedPack) {
    if (l < W / 2)
      set_lane(x.low, l, value);
    else
      set_lane(x.high, l - W / 2, value);
  } else {
    x.v[l] = value;
  }
}
template <typename T, int W, PackKind Kind>
MVPOSE_INLINE bool lane_is_set(const Mask<T, W, Kind>& m, int l) {
  if constexpr (Kind == kPairedPack)
    return l < W / 2 ? lane_is_set(m.low, l) : lane_is_set(m.high, l - W / 2);
  else
    return m.v[l] != 0;
}

template <typename T, int W>
MVPOSE_INLINE Lanes<T, W> load(const T* first, int64_t stride) {
  Lanes<T, W> x;
  for (int l = 0; l < W; ++l) set_lane(x, l, first[l * stride]);
  return x;
}
template <typename T, int W>
MVPOSE_INLINE Lanes<T, W> gather(const T* base, const int64_t* offsets) {
  Lanes<T, W> x;
  for (int l = 0; l < W; ++l) set_lane(x, l, base[offsets[l]]);
  return x;
}
#if defined(__has_builtin)
#if __has_builtin(__builtin_shufflevector)
#define MVPOSE_KERNEL_SHUFFLES 1
#endif
#endif

#if defined(MVPOSE_KERNEL_SHUFFLES)
// (a0, b0, a1, b1, ...) from the first halves of registers a and b, and from their second halves.
template <typename V, size_t... I>
MVPOSE_INLINE V interleave_first(V a, V b, std::index_sequence<I...>) {
  constexpr size_t R = sizeof...(I);
  return __builtin_shufflevector(a, b, (I % 2 == 0 ? I / 2 : R + I / 2)...);
}
template <typename V, size_t... I>
MVPOSE_INLINE V interleave_second(V a, V b, std::index_sequence<I...>) {
  constexpr size_t R = sizeof...(I);
  return __builtin_shufflevector(a, b, (I % 2 == 0 ? R / 2 + I / 2 : R + R / 2 + I / 2)...);
}
// An R x R block held in R registers of R lanes, transposed in them: log2 R rounds of
// interleaving register i with register i + R/2.
template <int R, typename V>
MVPOSE_INLINE void transpose(V* m) {
  for (int round = 1; round < R; round *= 2) {
    V out[R];
    for (int i = 0; i < R / 2; ++i) {
      out[2 * i] = interleave_first(m[i], m[i + R / 2], std::make_index_sequence<R>());
      out[2 * i + 1] = interleave_second(m[i], m[i + R / 2], std::make_index_sequence<R>());
    }
    for (int i = 0; i < R; ++i) m[i] = out[i];
  }
}
#endif

template <typename T, int W, PackKind Kind>
MVPOSE_INLINE bool every_lane(const Mask<T, W, Kind>& m) {
  bool all = true;
  for (int l = 0; l < W; ++l) all = all && lane_is_set(m, l);
  return all;
}
template <typename T, int W>
MVPOSE_INLINE void store(T* first, int64_t stride, const Lanes<T, W>& x) {
  for (int l = 0; l < W; ++l) first[l * stride] = get_lane(x, l);
}

// One register of the build: 8 floats or 4 doubles (one AVX register, two SSE ones), 16 floats
// or 8 doubles with AVX-512.
template <typename T>
constexpr int register_width() {
  return kRegisterBytes / sizeof(T);
}

// Whether a pack's W consecutive rows (its points' coordinates, or cameras) are loaded and stored
// as blocks of whole registers transposed in them, instead of lane by lane: where the pack is
// made of native registers (and then where a row is a whole number of them).
template <typename T, int W>
constexpr bool kBlockTransposes =
#if defined(MVPOSE_KERNEL_SHUFFLES)
    kPackKind<T, W> == kNativePack || kPackKind<T, W> == kPairedPack;
#else
    false;
#endif

#if defined(MVPOSE_KERNEL_SHUFFLES)
// Lanes of one register of a pack that kBlockTransposes moves in blocks.
template <typename T, int W>
constexpr int kBlockLanes = kPackKind<T, W> == kPairedPack ? W / 2 : W;

// A paired pack's rows as its two halves' (rows [0, W/2) and [W/2, W)): `move(half's rows, half's
// columns)` for each, on its first `Columns` columns, joined after a load and split before a
// store.
template <int Columns, typename T, int W, typename Move>
MVPOSE_INLINE void load_by_halves(const T* rows, int64_t row_length, Lanes<T, W>* columns,
                                  const Move& move) {
  Lanes<T, W / 2> low[Columns], high[Columns];
  move(rows, low);
  move(rows + W / 2 * row_length, high);
  for (int c = 0; c < Columns; ++c) columns[c] = {low[c], high[c]};
}
template <int Columns, typename T, int W, typename Move>
MVPOSE_INLINE void store_by_halves(T* rows, int64_t row_length, const Lanes<T, W>* columns,
                                   const Move& move) {
  Lanes<T, W / 2> low[Columns], high[Columns];
  for (int c = 0; c < Columns; ++c) {
    low[c] = columns[c].low;
    high[c] = columns[c].high;
  }
  move(rows, low);
  move(rows + W / 2 * row_length, high);
}

// Columns [block, block + R) of the pack's W rows, R = kBlockLanes: loaded as one register per
// row and R rows, transposed in them (a paired pack: each half's rows).
template <typename T, int W>
MVPOSE_INLINE void load_block(const T* rows, int64_t row_length, int64_t block,
                              Lanes<T, W>* columns) {
  constexpr int R = kBlockLanes<T, W>;
  if constexpr (kPackKind<T, W> == kPairedPack) {
    load_by_halves<R>(rows, row_length, columns,
                      [&](const T* half, auto* out) { load_block(half, row_length, block, out); });
  } else {
    using Values = typename Lanes<T, R>::Values;
    Values m[R];
    for (int l = 0; l < R; ++l) std::memcpy(&m[l], rows + l * row_length + block, sizeof(Values));
    transpose<R>(m);
    for (int c = 0; c < R; ++c) columns[c] = Lanes<T, R>(m[c]);
  }
}
template <typename T, int W>
MVPOSE_INLINE void store_block(T* rows, int64_t row_length, int64_t block,
                               const Lanes<T, W>* columns) {
  constexpr int R = kBlockLanes<T, W>;
  if constexpr (kPackKind<T, W> == kPairedPack) {
    store_by_halves<R>(rows, row_length, columns,
                       [&](T* half, const auto* in) { store_block(half, row_length, block, in); });
  } else {
    using Values = typename Lanes<T, R>::Values;
    Values m[R];
    for (int c = 0; c < R; ++c) m[c] = columns[c].v;
    transpose<R>(m);
    for (int l = 0; l < R; ++l) std::memcpy(rows + l * row_length + block, &m[l], sizeof(Values));
  }
}

// Whether rows of half a register (a point's 4 views x 2 coordinates in 16 floats of AVX-512)
// move in blocks too: as two blocks of half registers, which are native packs themselves.
template <typename T, int W>
constexpr bool kHalfBlockTransposes = kBlockTransposes<T, W> &&
                                      (kPackKind<T, kBlockLanes<T, W> / 2> == kNativePack);

// One register from two of half its width (a's lanes, then b's), and back.
template <typename Half, size_t... I>
MVPOSE_INLINE auto join(Half a, Half b, std::index_sequence<I...>) {
  return __builtin_shufflevector(a, b, I...);
}
template <size_t Offset, typename V, size_t... I>
MVPOSE_INLINE auto half_of(V x, std::index_sequence<I...>) {
  return __builtin_shufflevector(x, x, (Offset + I)...);
}

// Columns [block, block + R/2) of the pack's W rows, R = kBlockLanes, where a row holds fewer
// than R entries: rows [0, R/2) and [R/2, R) of each register as two blocks of half registers,
// joined (a paired pack: each half's rows).
template <typename T, int W>
MVPOSE_INLINE void load_half_block(const T* rows, int64_t row_length, int64_t block,
                                   Lanes<T, W>* columns) {
  constexpr int R = kBlockLanes<T, W>;
  constexpr int H = R / 2;
  if constexpr (kPackKind<T, W> == kPairedPack) {
    load_by_halves<H>(rows, row_length, columns, [&](const T* half, auto* out) {
      load_half_block(half, row_length, block, out);
    });
  } else {
    Lanes<T, H> first[H], second[H];
    load_block(rows, row_length, block, first);
    load_block(rows + H * row_length, row_length, block, second);
    for (int c = 0; c < H; ++c)
      columns[c] = Lanes<T, W>(join(first[c].v, second[c].v, std::make_index_sequence<R>()));
  }
}
template <typename T, int W>
MVPOSE_INLINE void store_half_block(T* rows, int64_t row_length, int64_t block,
                                    const Lanes<T, W>* columns) {
  constexpr int R = kBlockLanes<T, W>;
  constexpr int H = R / 2;
  if constexpr (kPackKind<T, W> == kPairedPack) {
    store_by_halves<H>(rows, row_length, columns, [&](T* half, const auto* in) {
      store_half_block(half, row_length, block, in);
    });
  } else {
    Lanes<T, H> first[H], second[H];
    for (int c = 0; c < H; ++c) {
      first[c] = Lanes<T, H>(half_of<0>(columns[c].v, std::make_index_sequence<H>()));
      second[c] = Lanes<T, H>(half_of<H>(columns[c].v, std::make_index_sequence<H>()));
    }
    store_block(rows, row_length, block, first);
    store_block(rows + H * row_length, row_length, block, second);
  }
}
#endif

// Moves a pack's W rows of `row_length` entries to or from columns: `block(first column)` for
// each block of whole registers where the pack and the row length allow it, `half_block(first
// column)` for each block of half registers where only those fit, else `entry(c)` for each
// column. (Generic lambdas: a block is compiled only for the packs that move blocks.)
template <typename T, int W, typename Block, typename HalfBlock, typename Entry>
MVPOSE_INLINE void by_columns(int64_t row_length, const Block& block, const HalfBlock& half_block,
                              const Entry& entry) {
#if defined(MVPOSE_KERNEL_SHUFFLES)
  if constexpr (kBlockTransposes<T, W>) {
    if (row_length % kBlockLanes<T, W> == 0) {
      for (int64_t first = 0; first < row_length; first += kBlockLanes<T, W>) block(first);
      return;
    }
  }
  if constexpr (kHalfBlockTransposes<T, W>) {
    if (row_length % (kBlockLanes<T, W> / 2) == 0) {
      for (int64_t first = 0; first < row_length; first += kBlockLanes<T, W> / 2) half_block(first);
      return;
    }
  }
#endif
  for (int64_t c = 0; c < row_length; ++c) entry(c);
}

// columns[c] gets entry c of each of the W rows (row l in lane l), c < row_length.
template <typename T, int W>
MVPOSE_INLINE void load_columns(const T* rows, int64_t row_length, Lanes<T, W>* columns) {
  by_columns<T, W>(
      row_length, [&](auto first) { load_block(rows, row_length, first, columns + first); },
      [&](auto first) { load_half_block(rows, row_length, first, columns + first); },
      [&](int64_t c) { columns[c] = load<T, W>(rows + c, row_length); });
}
// The inverse: lane l of every column to row l.
template <typename T, int W>
MVPOSE_INLINE void store_columns(T* rows, int64_t row_length, const Lanes<T, W>* columns) {
  by_columns<T, W>(
      row_length, [&](auto first) { store_block(rows, row_length, first, columns + first); },
      [&](auto first) { store_half_block(rows, row_length, first, columns + first); },
      [&](int64_t c) { store(rows + c, row_length, columns[c]); });
}

template <typename S>
MVPOSE_INLINE S dot3(const S* a, const S* b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
template <typename S>
MVPOSE_INLINE S dot4(const S* a, const S* b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
}
template <typename S>
MVPOSE_INLINE void cross(const S* a, const S* b, S* out) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

template <typename T>
T sqrt_epsilon() {
  return T(std::sqrt(std::numeric_limits<T>::epsilon()));
}
// The floor of every clamped square (float's smallest normal, in both types, as the tensor-op
// version uses).
template <typename T>
T tiny() {
  return T(std::numeric_limits<float>::min());
}

// One of a view's two rows of A, from the camera to the conditioned system.
template <typename T, int W>
struct ViewRows {
  using S = Lanes<T, W>;
  S raw[4];  // pʲ - uv_j p³, in the world frame
  S q[4];    // in the normalised world frame
  S inverse_length;
  Mask<T, W> length_clamped;
  S row[4];  // of the conditioned A
};

// One view of a pack: its inputs (unused views replaced by a harmless camera, as in
// triangulation.cpp) and the intermediate values the reverse pass reuses.
template <typename T, int W>
struct ViewState {
  using S = Lanes<T, W>;
  S uv[2];
  S camera[3][4];  // P as given
  S p[3][4];       // with confidences: P, or the harmless camera where the view is unused
  S weight;        // the confidence, 0 for an unused view
  Mask<T, W> used;
  // Of the camera as given (a property of the rig, kept while packs share it):
  S adjugate[3][3];  // columns of adj(M), M the left 3x3 block: M⁻¹ = adj(M) / det
  S minus_inverse_det;
  Mask<T, W> degenerate;  // no finite centre
  S camera_centre[3];     // -M⁻¹ p⁴
  // Of the point's frame:
  S centre[3];        // camera_centre, 0 where the view is unused
  Mask<T, W> in_rig;  // used and not degenerate
  S offset[3];        // centre - centroid
  S distance;         // |offset|, its square clamped
  Mask<T, W> distance_clamped;
  S relative;  // confidence / the point's largest
  S normalised_weight;
  ViewRows<T, W> rows[2];  // kept for the reverse pass only (PackSolver::solve<true>)

  // The camera the rows are made of.
  const S (&rows_camera(bool weighted) const)[3][4] { return weighted ? p : camera; }
};

// Solves a pack of W points (Algorithm 1 on the conditioned system of triangulation.cpp),
// keeping what its reverse pass needs.
template <typename T, int W>
class PackSolver {
 public:
  using S = Lanes<T, W>;
  using M = Mask<T, W>;

  PackSolver(const DltProblem<T>& problem)
      : problem_(problem),
        views_(static_cast<size_t>(problem.views)),
        view_bars_(static_cast<size_t>(problem.views)),
        point_columns_(static_cast<size_t>(problem.views * 2)),
        camera_columns_(static_cast<size_t>(problem.points_per_rig == 1 ? problem.views * 12 : 0)),
        iterates_(static_cast<size_t>(problem.iterations)) {}

  // Keep: store each view's rows for backward(). A forward pass alone builds them one view at a
  // time into the normal matrix, in registers: storing and loading them again cost more than
  // their arithmetic.
  template <bool Keep>
  void solve(int64_t first) {
    load_views(first);
    if (problem_.condition)
      condition();
    else
      plain_frame();
    factor_normal_matrix<Keep>();
    iterate();
  }

  // world[3 i + k] for the pack's points.
  void write_world(T* world) const {
    S x[3];
    to_world(x);
    const S nan = std::numeric_limits<T>::quiet_NaN();
    for (int k = 0; k < 3; ++k) store(world + k, 3, select(ok_, x[k], nan));
  }

  // Reverse pass of the last solve, for output gradients grad_world [W, 3].
  void backward(const T* grad_world, int64_t first, const DltGradients<T>& out) {
    // Only the gradients asked for: a training step needs the points' alone (its cameras and
    // view masks are data), which skips the adjoints of the conditioning and the centres.
    want_cameras_ = out.projections != nullptr;
    want_confidences_ = out.confidences != nullptr && problem_.confidences != nullptr;
    S world_bar[3];
    for (int k = 0; k < 3; ++k) world_bar[k] = load<T, W>(grad_world + k, 3);
    S x_bar[4], scale_bar = 0.0, shift_bar[3] = {0.0, 0.0, 0.0};
    to_world_backward(world_bar, x_bar, &scale_bar, shift_bar);
    S h_bar[4][4];
    iterate_backward(x_bar, h_bar);
    rows_backward(h_bar, &scale_bar, shift_bar);
    write_gradients(first, out);
  }

 private:
  void load_views(int64_t first) {
    const int64_t v_count = problem_.views;
    const bool weighted = problem_.confidences != nullptr;
    const T* points = problem_.points + first * v_count * 2;
    // The pack's cameras: one rig's, when all its points share one (each entry then one value
    // for every lane), else each point's own.
    const int64_t per_rig = problem_.points_per_rig;
    rig_ = per_rig == 1 ? (W == 1 ? first : -1)
                        : ((first + W - 1) / per_rig == first / per_rig ? first / per_rig : -1);
    const bool same_cameras = rig_ >= 0 && rig_ == camera_rig_;
    int64_t camera_offsets[W] = {};  // where the pack's points straddle rigs
    if (rig_ < 0 && per_rig > 1)
      for (int l = 0; l < W; ++l) camera_offsets[l] = (first + l) / per_rig * v_count * 12;
    used_count_ = 0.0;
    load_columns(points, v_count * 2, point_columns_.data());
    const bool own_cameras = rig_ < 0 && per_rig == 1;
    if (own_cameras)
      load_columns(problem_.projections + first * v_count * 12, v_count * 12,
                   camera_columns_.data());
    for (int64_t v = 0; v < v_count; ++v) {
      auto& view = views_[v];
      for (int j = 0; j < 2; ++j) view.uv[j] = point_columns_[v * 2 + j];
      if (!same_cameras)
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 4; ++c) {
            const T* entry = problem_.projections + v * 12 + r * 4 + c;
            view.camera[r][c] = rig_ >= 0     ? S(entry[rig_ * v_count * 12])
                                : own_cameras ? camera_columns_[v * 12 + r * 4 + c]
                                              : gather<T, W>(entry, camera_offsets);
          }
      if (weighted) {
        view.weight = load<T, W>(problem_.confidences + first * v_count + v, v_count);
        view.used = view.weight > S(0.0);  // false for NaN too
        // Unused views may hold anything (NaN for a missing camera): replace them by a harmless
        // camera before any arithmetic.
        for (auto& coordinate : view.uv) coordinate = select(view.used, coordinate, S(0.0));
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 4; ++c)
            view.p[r][c] = select(view.used, view.camera[r][c], S(r == c ? 1.0 : 0.0));
        view.weight = select(view.used, view.weight, S(0.0));
      } else {
        view.used = true;
        view.weight = 1.0;
      }
      used_count_ += select(view.used, S(1.0), S(0.0));
    }
    enough_ = used_count_ > S(1.5);
  }

  void plain_frame() {
    valid_ = enough_;
    scale_ = 1.0;
    for (auto& s : shift_) s = 0.0;
  }

  // Centres of the pack's cameras as given (degenerate ones flagged).
  void camera_centres() {
    for (auto& view : views_) {
      const S m[3][3] = {{view.camera[0][0], view.camera[0][1], view.camera[0][2]},
                         {view.camera[1][0], view.camera[1][1], view.camera[1][2]},
                         {view.camera[2][0], view.camera[2][1], view.camera[2][2]}};
      cross(m[1], m[2], view.adjugate[0]);
      cross(m[2], m[0], view.adjugate[1]);
      cross(m[0], m[1], view.adjugate[2]);
      const S det = dot3(m[0], view.adjugate[0]);
      // A block singular to working precision (|det| of the row-normalised block <= √eps) has
      // no finite centre.
      const S row_products = dot3(m[0], m[0]) * dot3(m[1], m[1]) * dot3(m[2], m[2]);
      view.degenerate = !(det * det > S(tolerance_squared_) * row_products);
      view.minus_inverse_det = -(S(1.0) / select(view.degenerate, S(1.0), det));
      for (int k = 0; k < 3; ++k)
        view.camera_centre[k] =
            (view.adjugate[0][k] * view.camera[0][3] + view.adjugate[1][k] * view.camera[1][3] +
             view.adjugate[2][k] * view.camera[2][3]) *
            view.minus_inverse_det;
    }
    camera_rig_ = rig_;
  }

  // The normalised world frame of the used cameras: centred on their mean centre, scaled by
  // their mean distance to it.
  void frame() {
    M any_degenerate = false;
    S rig_count = 0.0;
    for (auto& view : views_) {
      const M degenerate = view.degenerate & view.used;
      view.in_rig = view.used & !degenerate;
      for (int k = 0; k < 3; ++k) view.centre[k] = select(view.used, view.camera_centre[k], S(0.0));
      any_degenerate = any_degenerate | degenerate;
      rig_count += select(view.in_rig, S(1.0), S(0.0));
    }
    rig_count_ = clamp_min(rig_count, S(1.0));
    for (int k = 0; k < 3; ++k) {
      S sum = 0.0;
      for (const auto& view : views_) sum += select(view.in_rig, view.centre[k], S(0.0));
      shift_[k] = sum / rig_count_;
    }
    S spread = 0.0;
    for (auto& view : views_) {
      for (int k = 0; k < 3; ++k) view.offset[k] = view.centre[k] - shift_[k];
      const S squared = dot3(view.offset, view.offset);
      view.distance_clamped = squared < tiny_;
      view.distance = sqrt(clamp_min(squared, tiny_));
      spread += select(view.in_rig, view.distance, S(0.0));
    }
    spread = spread / rig_count_;
    // Coincident centres leave the point on a ray.
    const M coincident = !(spread > S(sqrt_epsilon_) * sqrt(dot3(shift_, shift_)));
    scale_ = select(coincident, S(1.0), spread);
    frame_valid_ = !(any_degenerate | coincident);
  }

  // The normalised world frame, unit rows and normalised confidences of triangulation.cpp.
  void condition() {
    const bool weighted = problem_.confidences != nullptr;
    if (rig_ < 0 || rig_ != camera_rig_) camera_centres();
    // Where every view of every point is used, the frame is the rig's: kept while packs share it.
    M all_used = true;
    for (const auto& view : views_) all_used = all_used & view.used;
    const bool rig_frame = rig_ >= 0 && every_lane(all_used);
    if (!rig_frame || rig_ != frame_rig_) frame();
    frame_rig_ = rig_frame ? rig_ : -1;
    valid_ = enough_ & frame_valid_;

    if (weighted) {
      S largest = 0.0;
      for (const auto& view : views_) largest = select(view.weight > largest, view.weight, largest);
      largest_ = select(largest > S(0.0), largest, S(1.0));
      S sum = 0.0;
      for (auto& view : views_) {
        view.relative = view.weight / largest_;
        sum += view.relative * view.relative;
      }
      const S mean_square = sum / clamp_min(used_count_, S(1.0));
      mean_square_clamped_ = mean_square < tiny_;
      weight_factor_ = rsqrt(clamp_min(mean_square, tiny_));
      for (auto& view : views_) view.normalised_weight = view.relative * weight_factor_;
    }
  }

  // Row j of a view: p¹ - u p³ or p² - v p³ (Eqs. 5-6 with the opposite sign), then in the
  // normalised world frame, of unit length and weighted by the normalised confidence (the plain
  // system: weighted by the confidence alone).
  MVPOSE_INLINE void make_row(const ViewState<T, W>& view, int j, ViewRows<T, W>* out) const {
    const bool weighted = problem_.confidences != nullptr;
    const auto& p = view.rows_camera(weighted);
    S* r = out->raw;
    for (int c = 0; c < 4; ++c) r[c] = p[j][c] - view.uv[j] * p[2][c];
    if (!problem_.condition) {
      for (int c = 0; c < 4; ++c) out->row[c] = r[c] * view.weight;
      return;
    }
    S* q = out->q;
    for (int c = 0; c < 3; ++c) q[c] = r[c] * scale_;
    q[3] = r[3] + dot3(r, shift_);
    const S squared = dot4(q, q);
    out->length_clamped = squared < tiny_;
    out->inverse_length = rsqrt(clamp_min(squared, tiny_));
    const S factor = weighted ? out->inverse_length * view.normalised_weight : out->inverse_length;
    for (int c = 0; c < 4; ++c) out->row[c] = q[c] * factor;
  }

  // Cholesky factor of AᵀA + σI (the identity's for points that cannot be triangulated, so that
  // their arithmetic stays finite).
  template <bool Keep>
  void factor_normal_matrix() {
    // The sums over views of each entry in the order of the views, whichever loop is outside.
    S h[4][4];
    for (int i = 0; i < 4; ++i)
      for (int k = 0; k <= i; ++k) h[i][k] = 0.0;
    for (auto& view : views_) {
      ViewRows<T, W> local[2];
      ViewRows<T, W>* rows = Keep ? view.rows : local;
      make_row(view, 0, &rows[0]);
      make_row(view, 1, &rows[1]);
      const S* a = rows[0].row;
      const S* b = rows[1].row;
      for (int i = 0; i < 4; ++i)
        for (int k = 0; k <= i; ++k) h[i][k] += a[i] * a[k] + b[i] * b[k];
    }
    for (int i = 0; i < 4; ++i)
      for (int k = 0; k <= i; ++k) {
        h[i][k] = select(valid_, h[i][k], S(i == k ? 1.0 : 0.0));
        if (i == k) h[i][k] += S(problem_.sigma);
      }
    inverse_diagonal_[0] = rsqrt(h[0][0]);
    for (int i = 1; i < 4; ++i) lower_[i][0] = h[i][0] * inverse_diagonal_[0];
    inverse_diagonal_[1] = rsqrt(h[1][1] - lower_[1][0] * lower_[1][0]);
    for (int i = 2; i < 4; ++i)
      lower_[i][1] = (h[i][1] - lower_[i][0] * lower_[1][0]) * inverse_diagonal_[1];
    inverse_diagonal_[2] =
        rsqrt(h[2][2] - lower_[2][0] * lower_[2][0] - lower_[2][1] * lower_[2][1]);
    lower_[3][2] = (h[3][2] - lower_[3][0] * lower_[2][0] - lower_[3][1] * lower_[2][1]) *
                   inverse_diagonal_[2];
    inverse_diagonal_[3] = rsqrt(h[3][3] - lower_[3][0] * lower_[3][0] -
                                 lower_[3][1] * lower_[3][1] - lower_[3][2] * lower_[3][2]);
  }

  // L y = x.
  MVPOSE_INLINE void forward_substitute(const S* x, S* y) const {
    y[0] = x[0] * inverse_diagonal_[0];
    y[1] = (x[1] - lower_[1][0] * y[0]) * inverse_diagonal_[1];
    y[2] = (x[2] - lower_[2][0] * y[0] - lower_[2][1] * y[1]) * inverse_diagonal_[2];
    y[3] = (x[3] - lower_[3][0] * y[0] - lower_[3][1] * y[1] - lower_[3][2] * y[2]) *
           inverse_diagonal_[3];
  }
  // Lᵀ z = y.
  MVPOSE_INLINE void back_substitute(const S* y, S* z) const {
    z[3] = y[3] * inverse_diagonal_[3];
    z[2] = (y[2] - lower_[3][2] * z[3]) * inverse_diagonal_[2];
    z[1] = (y[1] - lower_[2][1] * z[2] - lower_[3][1] * z[3]) * inverse_diagonal_[1];
    z[0] = (y[0] - lower_[1][0] * z[1] - lower_[2][0] * z[2] - lower_[3][0] * z[3]) *
           inverse_diagonal_[0];
  }
  // z = (AᵀA + σI)⁻¹ x.
  MVPOSE_INLINE void solve_shifted(const S* x, S* z) const {
    S y[4];
    forward_substitute(x, y);
    back_substitute(y, z);
  }
  MVPOSE_INLINE static void normalise(S* z) {
    const S inverse_norm = rsqrt(dot4(z, z));
    for (int c = 0; c < 4; ++c) z[c] = z[c] * inverse_norm;
  }

  // Algorithm 1 from the deterministic start (0, 0, 0, 1), the rig's centroid: iterates_[t] is
  // the start of iteration t, x_ the result.
  void iterate() {
    S x[4] = {0.0, 0.0, 0.0, 1.0};
    for (int64_t t = 0; t < problem_.iterations; ++t) {
      for (int c = 0; c < 4; ++c) iterates_[t][c] = x[c];
      S z[4];
      if (t == 0) {
        // For the start, L y = x has y = (0, 0, 0, 1/l33): a back substitution alone (the
        // factor goes with the normalisation).
        back_substitute(x, z);
      } else {
        solve_shifted(x, z);
      }
      normalise(z);
      for (int c = 0; c < 4; ++c) x[c] = z[c];
    }
    for (int c = 0; c < 4; ++c) x_[c] = x[c];
    // |w| below √eps puts the point more than 1/√eps rig sizes away: a point at infinity.
    ok_ = valid_ & (abs(x_[3]) > sqrt_epsilon_);
  }

  void to_world(S* world) const {
    const S factor = scale_ / select(ok_, x_[3], S(1.0));
    for (int k = 0; k < 3; ++k) world[k] = shift_[k] + x_[k] * factor;
  }

  void to_world_backward(const S* world_bar, S* x_bar, S* scale_bar, S* shift_bar) const {
    const S w = select(ok_, x_[3], S(1.0));
    const S factor = scale_ / w;
    S factor_bar = 0.0;
    for (int k = 0; k < 3; ++k) {
      shift_bar[k] += world_bar[k];
      x_bar[k] = world_bar[k] * factor;
      factor_bar += world_bar[k] * x_[k];
    }
    *scale_bar += factor_bar / w;
    x_bar[3] = -(factor_bar * factor / w);
  }

  // Through x_{t+1} = z / |z|, z = H⁻¹ x_t (H = AᵀA + σI symmetric): z̄ = (x̄ - x (x·x̄)) / |z|,
  // x̄_t = H⁻¹ z̄ and H̄ = -x̄_t zᵀ. h_bar gets dL/dH.
  void iterate_backward(S* x_bar, S (*h_bar)[4]) const {
    for (int i = 0; i < 4; ++i)
      for (int k = 0; k < 4; ++k) h_bar[i][k] = 0.0;
    for (int64_t t = problem_.iterations - 1; t >= 0; --t) {
      S z[4], x[4];
      solve_shifted(iterates_[t].data(), z);
      const S inverse_norm = rsqrt(dot4(z, z));
      for (int c = 0; c < 4; ++c) x[c] = z[c] * inverse_norm;
      const S along = dot4(x, x_bar);
      S z_bar[4], previous_bar[4];
      for (int c = 0; c < 4; ++c) z_bar[c] = (x_bar[c] - x[c] * along) * inverse_norm;
      solve_shifted(z_bar, previous_bar);
      for (int i = 0; i < 4; ++i)
        for (int k = 0; k < 4; ++k) h_bar[i][k] -= previous_bar[i] * z[k];
      for (int c = 0; c < 4; ++c) x_bar[c] = previous_bar[c];
    }
  }

  // From dL/dH back to the views' inputs, through the rows, the conditioning and the centres.
  void rows_backward(S (*h_bar)[4], S* scale_bar, S* shift_bar) {
    const bool weighted = problem_.confidences != nullptr;
    S symmetric[4][4];  // H = Σ row rowᵀ: d row = (H̄ + H̄ᵀ) row
    for (int i = 0; i < 4; ++i)
      for (int k = 0; k < 4; ++k) symmetric[i][k] = h_bar[i][k] + h_bar[k][i];
    S weight_factor_bar = 0.0;
    for (auto& view : views_) {
      auto& bar = view_bars_[&view - views_.data()];
      bar.weight = bar.normalised_weight = 0.0;  // what the loop below accumulates
      if (want_cameras_)
        for (auto& row : bar.p)
          for (auto& entry : row) entry = 0.0;
      for (int j = 0; j < 2; ++j) {
        S row_bar[4];
        const ViewRows<T, W>& rows = view.rows[j];
        for (int i = 0; i < 4; ++i) row_bar[i] = dot4(symmetric[i], rows.row);
        S raw_bar[4];
        if (!problem_.condition) {
          for (int c = 0; c < 4; ++c) raw_bar[c] = row_bar[c] * view.weight;
          if (want_confidences_) bar.weight += dot4(row_bar, rows.raw);
        } else {
          const S* q = rows.q;
          const S* r = rows.raw;
          const S factor =
              weighted ? rows.inverse_length * view.normalised_weight : rows.inverse_length;
          const S factor_bar = dot4(row_bar, q);
          S inverse_length_bar = factor_bar;
          if (weighted) {
            if (want_confidences_) bar.normalised_weight += factor_bar * rows.inverse_length;
            inverse_length_bar = factor_bar * view.normalised_weight;
          }
          const S il = rows.inverse_length;
          const S squared_bar =
              select(rows.length_clamped, S(0.0), S(-0.5) * inverse_length_bar * il * il * il);
          S q_bar[4];
          for (int c = 0; c < 4; ++c) q_bar[c] = row_bar[c] * factor + S(2.0) * squared_bar * q[c];
          for (int c = 0; c < 3; ++c) raw_bar[c] = q_bar[c] * scale_ + q_bar[3] * shift_[c];
          if (want_cameras_)  // the frame's shift and scale depend on the cameras alone
            for (int c = 0; c < 3; ++c) {
              *scale_bar += q_bar[c] * r[c];
              shift_bar[c] += q_bar[3] * r[c];
            }
          raw_bar[3] = q_bar[3];
        }
        // raw = pʲ - uv_j p³
        if (want_cameras_)
          for (int c = 0; c < 4; ++c) {
            bar.p[j][c] += raw_bar[c];
            bar.p[2][c] -= view.uv[j] * raw_bar[c];
          }
        bar.uv[j] = -dot4(raw_bar, view.rows_camera(weighted)[2]);
      }
      if (want_confidences_ && problem_.condition)
        weight_factor_bar += bar.normalised_weight * view.relative;
    }
    if (!problem_.condition) return;

    if (want_confidences_) {
      // normalised = relative · m^(-1/2), m = Σ relative² / n (clamped), relative = w / largest
      // (the largest taken as a constant, as the tensor-op version detaches it).
      const S f = weight_factor_;
      const S mean_square_bar =
          select(mean_square_clamped_, S(0.0), S(-0.5) * weight_factor_bar * f * f * f);
      const S per_view = S(2.0) * mean_square_bar / clamp_min(used_count_, S(1.0));
      for (size_t v = 0; v < views_.size(); ++v) {
        const auto& view = views_[v];
        const S relative_bar = view_bars_[v].normalised_weight * f + per_view * view.relative;
        view_bars_[v].weight = relative_bar / largest_;
      }
    }

    if (!want_cameras_) return;
    // spread = mean |centre - centroid| over the rig, centroid = mean centre.
    for (size_t v = 0; v < views_.size(); ++v) {
      const auto& view = views_[v];
      const S distance_bar = select(view.in_rig, *scale_bar / rig_count_, S(0.0));
      const S along = select(view.distance_clamped, S(0.0), distance_bar / view.distance);
      for (int k = 0; k < 3; ++k) {
        const S offset_bar = along * view.offset[k];
        view_bars_[v].centre[k] = offset_bar;
        shift_bar[k] -= offset_bar;
      }
    }
    for (size_t v = 0; v < views_.size(); ++v) {
      const auto& view = views_[v];
      auto& bar = view_bars_[v];
      for (int k = 0; k < 3; ++k)
        bar.centre[k] += select(view.in_rig, shift_bar[k] / rig_count_, S(0.0));
      // centre = -M⁻¹ p⁴: d centre = -M⁻¹ (dM centre + dp⁴), so with g = M⁻ᵀ centre_bar,
      // p̄⁴ = -g and M̄ = -g centreᵀ; M⁻ᵀ's rows are adj(M)'s columns over det.
      for (int r = 0; r < 3; ++r) {
        const S g = -(dot3(view.adjugate[r], bar.centre) * view.minus_inverse_det);
        bar.p[r][3] -= g;
        for (int c = 0; c < 3; ++c) bar.p[r][c] -= g * view.centre[c];
      }
    }
  }

  void write_gradients(int64_t first, const DltGradients<T>& out) {
    const int64_t v_count = problem_.views;
    const S zero = 0.0;
    for (int64_t v = 0; v < v_count; ++v) {
      const auto& bar = view_bars_[v];
      // Unused views and points that are NaN get exactly zero, whatever their inputs hold.
      const M keep = ok_ & views_[v].used;
      if (out.points)
        for (int j = 0; j < 2; ++j) point_columns_[v * 2 + j] = select(keep, bar.uv[j], zero);
      if (out.projections)
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 4; ++c)
            camera_columns_[v * 12 + r * 4 + c] = select(keep, bar.p[r][c], zero);
      if (want_confidences_)
        store(out.confidences + first * v_count + v, v_count, select(keep, bar.weight, zero));
    }
    if (out.points)
      store_columns(out.points + first * v_count * 2, v_count * 2, point_columns_.data());
    if (out.projections)
      store_columns(out.projections + first * v_count * 12, v_count * 12, camera_columns_.data());
  }

  // Adjoints of one view's inputs and of the intermediates more than one term feeds.
  struct ViewBar {
    S uv[2];
    S p[3][4];
    S weight;
    S normalised_weight;
    S centre[3];
  };

  const DltProblem<T>& problem_;
  // Constants, made once (not counted as arithmetic per point).
  const S sqrt_epsilon_ = sqrt_epsilon<T>();
  const T tolerance_squared_ = T(std::numeric_limits<T>::epsilon());
  const S tiny_ = tiny<T>();
  std::vector<ViewState<T, W>> views_;
  std::vector<ViewBar> view_bars_;
  // A pack's rows of inputs or gradients as columns, one per coordinate (load_columns): its
  // points' [V, 2], and its cameras' [V, 3, 4] where each point has its own.
  std::vector<S> point_columns_, camera_columns_;
  std::vector<std::array<S, 4>> iterates_;  // the start of each iteration
  S used_count_, rig_count_;
  M enough_, frame_valid_, valid_, ok_;
  // The rig of the pack's points (-1 where they have more than one), and those whose camera
  // centres and frame the pack's state holds.
  int64_t rig_ = -1, camera_rig_ = -1, frame_rig_ = -1;
  S shift_[3], scale_;         // x_world = shift + scale x_normalised
  S largest_, weight_factor_;  // confidence normalisation
  M mean_square_clamped_;
  S lower_[4][4], inverse_diagonal_[4];  // Cholesky factor of AᵀA + σI
  S x_[4];                               // the solution, unit length
  bool want_cameras_ = true, want_confidences_ = true;
};

// Asks for the cache lines of `count` entries from `first` (Write: to be written): a pack's rows
// that are in none of the caches stall its loads where the hardware prefetcher has not guessed.
template <int Write = 0, typename T>
MVPOSE_INLINE void prefetch(const T* first, int64_t count) {
  constexpr uintptr_t kLine = 64;
  // Every line the entries touch, from the one the first starts in.
  const uintptr_t begin = reinterpret_cast<uintptr_t>(first);
  const uintptr_t end = begin + static_cast<uintptr_t>(count) * sizeof(T);
  for (uintptr_t line = begin & ~(kLine - 1); line < end; line += kLine)
    __builtin_prefetch(reinterpret_cast<const void*>(line), Write);
}

// The inputs of points [first, first + count): their coordinates, confidences and own cameras.
template <typename T>
MVPOSE_INLINE void prefetch_inputs(const DltProblem<T>& problem, int64_t first, int64_t count) {
  const int64_t v_count = problem.views;
  prefetch(problem.points + first * v_count * 2, count * v_count * 2);
  if (problem.confidences) prefetch(problem.confidences + first * v_count, count * v_count);
  if (problem.points_per_rig == 1)
    prefetch(problem.projections + first * v_count * 12, count * v_count * 12);
}

// Solves points [begin, end) in packs of two registers, then of halving widths down to 32 bytes,
// then one by one, and hands each pack to `use(solver, first point)`; `ahead(first point, count)`
// is called for the next pack's points while this one is solved. Keep: for a reverse pass
// (PackSolver::solve).
template <bool Keep, typename T, int W = 2 * register_width<T>(), typename Use, typename Ahead>
void solve_range(const DltProblem<T>& problem, int64_t begin, int64_t end, const Use& use,
                 const Ahead& ahead) {
  int64_t i = begin;
  if (end - begin >= W) {
    PackSolver<T, W> pack(problem);
    for (; i + W <= end; i += W) {
      if (i + 2 * W <= end) {
        prefetch_inputs(problem, i + W, W);
        ahead(i + W, W);
      }
      pack.template solve<Keep>(i);
      use(pack, i);
    }
  }
  if constexpr (W > 1)
    solve_range<Keep, T, (W * sizeof(T) > 32 ? W / 2 : 1)>(problem, i, end, use, ahead);
}

template <typename T>
void forward_range(const DltProblem<T>& problem, int64_t begin, int64_t end, T* world) {
  solve_range</*Keep=*/false>(
      problem, begin, end,
      [&](const auto& pack, int64_t first) { pack.write_world(world + 3 * first); },
      [&](int64_t first, int64_t count) { prefetch<1>(world + 3 * first, 3 * count); });
}

template <typename T>
void backward_range(const DltProblem<T>& problem, const T* grad_world, int64_t begin, int64_t end,
                    const DltGradients<T>& gradients) {
  const int64_t v_count = problem.views;
  solve_range</*Keep=*/true>(
      problem, begin, end,
      [&](auto& pack, int64_t first) { pack.backward(grad_world + 3 * first, first, gradients); },
      [&](int64_t first, int64_t count) {
        prefetch(grad_world + 3 * first, 3 * count);
        if (gradients.points)
          prefetch<1>(gradients.points + first * v_count * 2, count * v_count * 2);
      });
}

// Runs `rounds` rounds of `step` on 12 independent chains of one register (2 operations each per
// round): enough independent work to hide each operation's latency, and with two constants 14
// registers (of 16 with AVX, 32 with AVX-512), none spilled.
constexpr int kProbeChains = 12;
constexpr int64_t kOperationsPerProbeRound = kProbeChains * register_width<float>() * 2;
template <typename Step>
float run_chains(int64_t rounds, const Step& step) {
  constexpr int kChains = kProbeChains;
  constexpr int kWidth = register_width<float>();
  Lanes<float, kWidth> chain[kChains];
  for (int i = 0; i < kChains; ++i) chain[i] = 1.0f + 0.01f * static_cast<float>(i);
  for (int64_t round = 0; round < rounds; ++round)
    for (auto& x : chain) x = step(x);
  float sum = 0;
  for (const auto& x : chain)
    for (int l = 0; l < kWidth; ++l) sum += get_lane(x, l);
  return sum;
}

// A multiply and an add per chain and round.
float probe(int64_t rounds) {
  using S = Lanes<float, register_width<float>()>;
  const S factor = 0.9999f, offset = 1e-4f;
  return run_chains(rounds, [&](const S& x) { return x * factor + offset; });
}

// A square root and a division per chain and round.
float slow_probe(int64_t rounds) {
  using S = Lanes<float, register_width<float>()>;
  const S numerator = 1.5f;
  return run_chains(rounds, [&](const S& x) { return numerator / sqrt(x); });
}

}  // namespace

/// One build's entry points (dlt_sii_kernel_impl.h), for the dispatch in dlt_sii_kernel.cpp.
struct KernelEntries {
  void (*forward_float)(const DltProblem<float>&, int64_t, int64_t, float*);
  void (*forward_double)(const DltProblem<double>&, int64_t, int64_t, double*);
  void (*backward_float)(const DltProblem<float>&, const float*, int64_t, int64_t,
                         const DltGradients<float>&);
  void (*backward_double)(const DltProblem<double>&, const double*, int64_t, int64_t,
                          const DltGradients<double>&);
  float (*probe)(int64_t rounds);
  float (*slow_probe)(int64_t rounds);
  int64_t probe_operations_per_round;
};

extern const KernelEntries MVPOSE_KERNEL_ENTRIES;
const KernelEntries MVPOSE_KERNEL_ENTRIES = {&forward_range<float>,
                                             &forward_range<double>,
                                             &backward_range<float>,
                                             &backward_range<double>,
                                             &probe,
                                             &slow_probe,
                                             kOperationsPerProbeRound};

}  // namespace mvpose::geometry::kernel
