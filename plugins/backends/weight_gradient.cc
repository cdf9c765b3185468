// The weight gradient of a dense layer, out = x^T g, as an XLA FFI custom call (CPU).
//
// x is (rows, k) and g is (rows, n), both row-major; out is (k, n). XLA's CPU backend runs
// this contraction over the batch on its own dot emitter, at a third to a half of the rate
// of the layer's forward product (benchmarks/README.md, roofline). Here the batch is taken
// in chunks of 256 rows (a chunk of x and g stays in the core's cache); within a chunk,
// every block of 8 rows by 2 vectors of out (32 float or 16 double columns) is accumulated
// in registers while the chunk's rows stream through: per batch row, 2 vector loads of g,
// 8 broadcasts of x and 16 fused multiply-adds; then added to out. Columns past the last
// whole vector are summed one by one. Each output element is the sum over the batch in row
// order.

#include <algorithm>
#include <cstdint>
#include <cstring>

#include "xla/ffi/api/ffi.h"

namespace ffi = xla::ffi;

namespace {

template <typename T>
struct Vector;

template <>
struct Vector<float> {
  typedef float Type __attribute__((vector_size(64)));
  static constexpr int kLanes = 16;
};

template <>
struct Vector<double> {
  typedef double Type __attribute__((vector_size(64)));
  static constexpr int kLanes = 8;
};

constexpr int kBlockRows = 8;

// out[k0 : k0 + R, n0 : n0 + C * lanes] for R <= 8 rows of out and C vectors of columns.
template <typename T, int R, int C>
void Block(const T* x, const T* g, T* out, int64_t rows, int64_t k, int64_t n, int64_t k0,
           int64_t n0) {
  using V = typename Vector<T>::Type;
  constexpr int kLanes = Vector<T>::kLanes;
  V sums[R][C];
  for (int i = 0; i < R; ++i) {
    for (int c = 0; c < C; ++c) {
      std::memcpy(&sums[i][c], out + (k0 + i) * n + n0 + c * kLanes, sizeof(V));
    }
  }
  for (int64_t b = 0; b < rows; ++b) {
    const T* x_row = x + b * k + k0;
    const T* g_row = g + b * n + n0;
    V g_vectors[C];
    for (int c = 0; c < C; ++c) std::memcpy(&g_vectors[c], g_row + c * kLanes, sizeof(V));
    for (int i = 0; i < R; ++i) {
      const V x_value = V{} + x_row[i];
      for (int c = 0; c < C; ++c) sums[i][c] += x_value * g_vectors[c];
    }
  }
  for (int i = 0; i < R; ++i) {
    for (int c = 0; c < C; ++c) {
      std::memcpy(out + (k0 + i) * n + n0 + c * kLanes, &sums[i][c], sizeof(V));
    }
  }
}

template <typename T, int C>
void RowBlock(const T* x, const T* g, T* out, int64_t rows, int64_t k, int64_t n, int64_t k0,
              int64_t n0, int64_t block_rows) {
  switch (block_rows) {
    case 8: return Block<T, 8, C>(x, g, out, rows, k, n, k0, n0);
    case 7: return Block<T, 7, C>(x, g, out, rows, k, n, k0, n0);
    case 6: return Block<T, 6, C>(x, g, out, rows, k, n, k0, n0);
    case 5: return Block<T, 5, C>(x, g, out, rows, k, n, k0, n0);
    case 4: return Block<T, 4, C>(x, g, out, rows, k, n, k0, n0);
    case 3: return Block<T, 3, C>(x, g, out, rows, k, n, k0, n0);
    case 2: return Block<T, 2, C>(x, g, out, rows, k, n, k0, n0);
    default: return Block<T, 1, C>(x, g, out, rows, k, n, k0, n0);
  }
}

// out += x^T g over the rows given (out's blocks start from its current values).
template <typename T>
void AddWeightGradient(const T* x, const T* g, T* out, int64_t rows, int64_t k, int64_t n) {
  constexpr int kLanes = Vector<T>::kLanes;
  for (int64_t k0 = 0; k0 < k; k0 += kBlockRows) {
    const int64_t block_rows = std::min<int64_t>(kBlockRows, k - k0);
    int64_t n0 = 0;
    for (; n0 + 2 * kLanes <= n; n0 += 2 * kLanes) {
      RowBlock<T, 2>(x, g, out, rows, k, n, k0, n0, block_rows);
    }
    for (; n0 + kLanes <= n; n0 += kLanes) {
      RowBlock<T, 1>(x, g, out, rows, k, n, k0, n0, block_rows);
    }
    for (int64_t i = k0; i < k0 + block_rows; ++i) {
      for (int64_t j = n0; j < n; ++j) {
        T sum = out[i * n + j];
        for (int64_t b = 0; b < rows; ++b) sum += x[b * k + i] * g[b * n + j];
        out[i * n + j] = sum;
      }
    }
  }
}

constexpr int64_t kChunkRows = 256;

template <typename T>
void WeightGradient(const T* x, const T* g, T* out, int64_t rows, int64_t k, int64_t n) {
  std::fill(out, out + k * n, T{0});
  for (int64_t b0 = 0; b0 < rows; b0 += kChunkRows) {
    const int64_t chunk = std::min<int64_t>(kChunkRows, rows - b0);
    AddWeightGradient<T>(x + b0 * k, g + b0 * n, out, chunk, k, n);
  }
}

template <ffi::DataType D, typename T>
ffi::Error Handler(ffi::Buffer<D> x, ffi::Buffer<D> g, ffi::ResultBuffer<D> out) {
  const auto x_shape = x.dimensions();
  const auto g_shape = g.dimensions();
  const auto out_shape = out->dimensions();
  if (x_shape.size() != 2 || g_shape.size() != 2 || x_shape[0] != g_shape[0] ||
      out_shape.size() != 2 || out_shape[0] != x_shape[1] || out_shape[1] != g_shape[1]) {
    return ffi::Error(ffi::ErrorCode::kInvalidArgument,
                      "weight gradient: x (rows, k), g (rows, n) and out (k, n) expected");
  }
  WeightGradient<T>(x.typed_data(), g.typed_data(), out->typed_data(), x_shape[0],
                    x_shape[1], g_shape[1]);
  return ffi::Error::Success();
}

}  // namespace

XLA_FFI_DEFINE_HANDLER_SYMBOL(PhbenchWeightGradientF32, (Handler<ffi::F32, float>),
                              ffi::Ffi::Bind()
                                  .Arg<ffi::Buffer<ffi::F32>>()
                                  .Arg<ffi::Buffer<ffi::F32>>()
                                  .Ret<ffi::Buffer<ffi::F32>>());

XLA_FFI_DEFINE_HANDLER_SYMBOL(PhbenchWeightGradientF64, (Handler<ffi::F64, double>),
                              ffi::Ffi::Bind()
                                  .Arg<ffi::Buffer<ffi::F64>>()
                                  .Arg<ffi::Buffer<ffi::F64>>()
                                  .Ret<ffi::Buffer<ffi::F64>>());
