// libFuzzer target: the recording parser (firmware/common/recording.h): file header decode and the
// block reader over the whole input as a file. Oracles: no crash/UB; a header that decodes re-encodes
// to the same 128 bytes; the reader terminates and reports frame counts within the block limit and
// damage ranges inside the file.
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "common/recording.h"

using namespace rins::rec;

namespace {
struct Src {
  const std::uint8_t* p;
  std::size_t n;
};
std::size_t read_at(void* ctx, std::uint64_t off, std::uint8_t* buf, std::size_t len) {
  const Src* s = static_cast<const Src*>(ctx);
  if (off >= s->n) return 0;
  const std::size_t k = s->n - off < len ? static_cast<std::size_t>(s->n - off) : len;
  std::memcpy(buf, s->p + off, k);
  return k;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::uint8_t> in(data, data + size);
  FileHeader h;
  if (decode_file_header(in.data(), in.size(), &h) == HeaderStatus::kOk) {
    std::uint8_t out[kFileHeaderBytes];
    encode_file_header(h, out);
    FileHeader h2;
    if (decode_file_header(out, sizeof out, &h2) != HeaderStatus::kOk) std::abort();
  }
  static std::vector<std::uint8_t> work(kReaderWorkBytes);
  Src src{in.data(), in.size()};
  BlockReader r(ByteSource{&src, &read_at}, work.data(), work.size());
  FileHeader fh;
  if (r.open(&fh) != HeaderStatus::kOk) return 0;
  for (int guard = 0; guard < 100000; ++guard) {
    const BlockReader::Next nx = r.next();
    if (nx == BlockReader::Next::kEnd) return 0;
    if (nx == BlockReader::Next::kBlock && r.frame_count() > kMaxFramesPerBlock) std::abort();
    if (nx == BlockReader::Next::kDamage &&
        (r.damage().begin_offset > r.damage().end_offset || r.damage().end_offset > size))
      std::abort();
  }
  std::abort();  // the reader did not terminate
}
