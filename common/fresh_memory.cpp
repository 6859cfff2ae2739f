#include "common/fresh_memory.h"

#include <sys/mman.h>
#include <unistd.h>

#include <new>
#include <utility>

namespace mocast {
namespace {

constexpr size_t kHugePage = size_t(2) << 20;

size_t round_up(size_t v, size_t to) { return (v + to - 1) / to * to; }

void advise_range(void* start, size_t bytes) {
#ifdef MADV_HUGEPAGE
  madvise(start, bytes, MADV_HUGEPAGE);  // advice only: failure leaves small pages
#else
  (void)start;
  (void)bytes;
#endif
}

}  // namespace

ZeroedBuffer::ZeroedBuffer(size_t bytes) {
  if (bytes == 0) return;
  if (bytes < kHugePage) {
    mapped_ = round_up(bytes, size_t(sysconf(_SC_PAGESIZE)));
    void* p = mmap(nullptr, mapped_, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
    data_ = static_cast<uint8_t*>(p);
  } else {
    // Map one huge page more than needed and unmap the unaligned head and tail, so that every
    // byte lies in a whole, aligned 2 MiB page.
    mapped_ = round_up(bytes, kHugePage);
    void* p = mmap(nullptr, mapped_ + kHugePage, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
    const uintptr_t raw = reinterpret_cast<uintptr_t>(p);
    const uintptr_t aligned = round_up(raw, kHugePage);
    if (aligned > raw) munmap(p, aligned - raw);
    const uintptr_t end = aligned + mapped_;
    if (raw + mapped_ + kHugePage > end) munmap(reinterpret_cast<void*>(end), raw + mapped_ + kHugePage - end);
    data_ = reinterpret_cast<uint8_t*>(aligned);
    advise_range(data_, mapped_);
  }
  size_ = bytes;
}

ZeroedBuffer::~ZeroedBuffer() {
  if (data_) munmap(data_, mapped_);
}

ZeroedBuffer::ZeroedBuffer(ZeroedBuffer&& other) noexcept
    : data_(std::exchange(other.data_, nullptr)),
      size_(std::exchange(other.size_, 0)),
      mapped_(std::exchange(other.mapped_, 0)) {}

ZeroedBuffer& ZeroedBuffer::operator=(ZeroedBuffer&& other) noexcept {
  if (this != &other) {
    if (data_) munmap(data_, mapped_);
    data_ = std::exchange(other.data_, nullptr);
    size_ = std::exchange(other.size_, 0);
    mapped_ = std::exchange(other.mapped_, 0);
  }
  return *this;
}

void advise_huge_pages(void* data, size_t bytes) {
  const uintptr_t begin = round_up(reinterpret_cast<uintptr_t>(data), kHugePage);
  const uintptr_t end = (reinterpret_cast<uintptr_t>(data) + bytes) / kHugePage * kHugePage;
  if (end > begin) advise_range(reinterpret_cast<void*>(begin), end - begin);
}

}  // namespace mocast
