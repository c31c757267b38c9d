#pragma once
// Dense row-major 3-D arrays and the fixed axis orders of every radar cube in r2s2.
//
// Axis orders (the single documented place; docs/conventions.md repeats them):
//   AdcCube            (virtual channel, chirp, sample)       raw ADC data, channels in RadarConfig order
//   RangeDopplerCube   (virtual channel, range bin, Doppler bin), Doppler fftshifted (zero velocity centred)
//   RdaCube            (range bin, Doppler bin, azimuth bin)   beamformer output
//   RangeAzimuthMap    Array2 (range bin, azimuth bin)         non-coherent over Doppler
#include <complex>
#include <cstddef>
#include <cstdlib>
#include <new>
#include <vector>

namespace r2s2 {

using cfloat = std::complex<float>;
using cdouble = std::complex<double>;

// 64-byte aligned allocator so FFT plans made on one buffer run on any other (SIMD alignment).
template <class T>
struct AlignedAllocator {
  using value_type = T;
  AlignedAllocator() = default;
  template <class U>
  AlignedAllocator(const AlignedAllocator<U>&) {}
  T* allocate(std::size_t n) {
    void* p = std::aligned_alloc(64, ((n * sizeof(T) + 63) / 64) * 64);
    if (!p) throw std::bad_alloc();
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t) { std::free(p); }
  template <class U>
  bool operator==(const AlignedAllocator<U>&) const { return true; }
  template <class U>
  bool operator!=(const AlignedAllocator<U>&) const { return false; }
};

template <class T>
class Array3 {
 public:
  Array3() = default;
  Array3(std::size_t n0, std::size_t n1, std::size_t n2, T fill = T())
      : n_{n0, n1, n2}, data_(n0 * n1 * n2, fill), ptr_(data_.data()) {}

  // A view of n0 x n1 x n2 elements that someone else owns (a NumPy array's buffer), so inputs cross
  // without a copy. The owner keeps the memory alive while the view is used. Copying a view copies the
  // elements into an owning array; moving it moves the view.
  static Array3 view(T* data, std::size_t n0, std::size_t n1, std::size_t n2) {
    Array3 a;
    a.n_[0] = n0, a.n_[1] = n1, a.n_[2] = n2;
    a.ptr_ = data;
    return a;
  }
  bool is_view() const { return ptr_ != nullptr && data_.empty(); }

  Array3(const Array3& o) : n_{o.n_[0], o.n_[1], o.n_[2]}, data_(o.ptr_, o.ptr_ + o.size()), ptr_(data_.data()) {}
  Array3(Array3&& o) noexcept
      : n_{o.n_[0], o.n_[1], o.n_[2]}, ptr_(o.is_view() ? o.ptr_ : nullptr) {
    if (!o.is_view()) {
      data_ = std::move(o.data_);
      ptr_ = data_.data();
    }
    o.reset();
  }
  Array3& operator=(const Array3& o) {
    if (this != &o) *this = Array3(o);
    return *this;
  }
  Array3& operator=(Array3&& o) noexcept {
    if (this != &o) {
      n_[0] = o.n_[0], n_[1] = o.n_[1], n_[2] = o.n_[2];
      if (o.is_view()) {
        data_.clear();
        data_.shrink_to_fit();
        ptr_ = o.ptr_;
      } else {
        data_ = std::move(o.data_);
        ptr_ = data_.data();
      }
      o.reset();
    }
    return *this;
  }

  std::size_t dim(int axis) const { return n_[axis]; }
  std::size_t size() const { return n_[0] * n_[1] * n_[2]; }
  bool empty() const { return size() == 0; }
  T& operator()(std::size_t i, std::size_t j, std::size_t k) { return ptr_[(i * n_[1] + j) * n_[2] + k]; }
  const T& operator()(std::size_t i, std::size_t j, std::size_t k) const { return ptr_[(i * n_[1] + j) * n_[2] + k]; }
  T* data() { return ptr_; }
  const T* data() const { return ptr_; }
  // Pointer to the contiguous last-axis row (i, j, :).
  T* row(std::size_t i, std::size_t j) { return ptr_ + (i * n_[1] + j) * n_[2]; }
  const T* row(std::size_t i, std::size_t j) const { return ptr_ + (i * n_[1] + j) * n_[2]; }
  // Pointer to the contiguous plane (i, :, :).
  T* plane(std::size_t i) { return ptr_ + i * n_[1] * n_[2]; }
  const T* plane(std::size_t i) const { return ptr_ + i * n_[1] * n_[2]; }

 private:
  void reset() {
    n_[0] = n_[1] = n_[2] = 0;
    data_.clear();
    ptr_ = nullptr;
  }
  std::size_t n_[3] = {0, 0, 0};
  std::vector<T, AlignedAllocator<T>> data_;
  T* ptr_ = nullptr;  // data_.data(), or the viewed memory
};

template <class T>
class Array2 {
 public:
  Array2() = default;
  Array2(std::size_t rows, std::size_t cols, T fill = T()) : rows_(rows), cols_(cols), data_(rows * cols, fill) {}
  std::size_t rows() const { return rows_; }
  std::size_t cols() const { return cols_; }
  std::size_t size() const { return data_.size(); }
  T& operator()(std::size_t r, std::size_t c) { return data_[r * cols_ + c]; }
  const T& operator()(std::size_t r, std::size_t c) const { return data_[r * cols_ + c]; }
  T* data() { return data_.data(); }
  const T* data() const { return data_.data(); }
  T* row(std::size_t r) { return data_.data() + r * cols_; }
  const T* row(std::size_t r) const { return data_.data() + r * cols_; }

 private:
  std::size_t rows_ = 0, cols_ = 0;
  std::vector<T, AlignedAllocator<T>> data_;
};

// (virtual channel, chirp, sample). Real-sampled data keeps zero imaginary parts.
using AdcCube = Array3<cfloat>;
// (virtual channel, range bin, Doppler bin), Doppler fftshifted.
using RangeDopplerCube = Array3<cfloat>;
// (range bin, Doppler bin, azimuth bin).
using RdaCube = Array3<cfloat>;
// (range bin, azimuth bin) power.
using RangeAzimuthMap = Array2<float>;

}  // namespace r2s2
