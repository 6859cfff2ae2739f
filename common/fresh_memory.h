// Large buffers that are written soon after they are allocated.
//
// The first touch of fresh memory costs one page fault per 4 KiB page, and on the VMs mocast
// runs on a fault costs 10-20 us: the 20-odd MB a decoder fills would spend more time faulting
// than decoding. Transparent huge pages make it one fault per 2 MiB, but THP is usually in
// "madvise" mode, so a buffer has to ask for it, on 2 MiB-aligned ranges, before its first touch.
// Where THP is missing or off the requests are no-ops and the memory behaves as usual.
//
// Thread safety: a ZeroedBuffer is a plain owner of memory; distinct bytes may be written by
// distinct threads.
#pragma once

#include <cstddef>
#include <cstdint>

namespace mocast {

// A fixed-size zero-filled byte buffer in its own anonymous mapping (zero pages from the kernel,
// so no memset), aligned to and advised for 2 MiB pages when it is at least that large.
// Throws std::bad_alloc when the mapping fails. Move-only.
class ZeroedBuffer {
 public:
  ZeroedBuffer() = default;
  explicit ZeroedBuffer(size_t bytes);
  ~ZeroedBuffer();
  ZeroedBuffer(ZeroedBuffer&& other) noexcept;
  ZeroedBuffer& operator=(ZeroedBuffer&& other) noexcept;
  ZeroedBuffer(const ZeroedBuffer&) = delete;
  ZeroedBuffer& operator=(const ZeroedBuffer&) = delete;

  uint8_t* data() const { return data_; }
  size_t size() const { return size_; }

 private:
  uint8_t* data_ = nullptr;
  size_t size_ = 0;
  size_t mapped_ = 0;  // bytes of the mapping at data_ (size_ rounded up to whole pages)
};

// Asks for huge pages on the whole 2 MiB pages inside [data, data + bytes): memory the caller
// owns exclusively and has not touched yet, such as the storage of a just-reserved std::vector
// (allocations that large come straight from the kernel). The parts before the first and after
// the last 2 MiB boundary keep small pages.
void advise_huge_pages(void* data, size_t bytes);

}  // namespace mocast
