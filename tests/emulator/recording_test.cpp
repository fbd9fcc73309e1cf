// Recordings: round trip, flipped bits, cut tail, inserted junk, lost block, foreign/damaged/
// unsupported headers; the heap-free firmware reader over a memory source.
#include <gtest/gtest.h>

#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "common/crc32.h"
#include "common/recording.h"
#include "emu/frame_generator.h"
#include "emu/recording.h"

using namespace rins;
using namespace rins::emu;

namespace {

constexpr int kFrames = 1000;
constexpr int kPerBlock = 64;
constexpr std::size_t kBlockBytes = rec::kBlockHeaderBytes + kPerBlock * kFrameBytes;

std::string tmp(const std::string& name) {
  return ::testing::TempDir() + "emu_rec_" + name + "_" + std::to_string(::getpid()) + ".rec";
}

std::vector<std::uint8_t> read_all(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(f), {});
}
void write_all(const std::string& p, const std::vector<std::uint8_t>& b) {
  std::ofstream f(p, std::ios::binary);
  f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

// Frames from the generator (real content) and a recording of them.
struct Fixture {
  Scenario s = default_scenario();
  std::vector<std::array<std::uint8_t, kFrameBytes>> frames;
  std::string path;
  explicit Fixture(const std::string& name) : path(tmp(name)) {
    GeneratorOptions o;
    o.duration_s = kFrames * s.sample_period_s();
    FrameGenerator g(s, 5, o);
    std::array<std::uint8_t, kFrameBytes> f;
    while (g.next(f.data())) frames.push_back(f);
    RecordingWriter w(path, make_header(s, 5), kPerBlock);
    for (auto& fr : frames) w.write(fr.data());
    w.close();
  }
  ~Fixture() { std::remove(path.c_str()); }
};

struct ReadResult {
  std::vector<std::uint64_t> index;
  std::vector<rec::Damage> damage;
  int mismatches = 0;
};
ReadResult read_back(const Fixture& fx, const std::string& path) {
  ReadResult r;
  RecordingReader rd(path);
  std::uint8_t f[kFrameBytes];
  while (rd.next(f)) {
    const std::uint64_t i = rd.frame_index();
    r.index.push_back(i);
    if (i >= fx.frames.size() || std::memcmp(f, fx.frames[i].data(), kFrameBytes) != 0) ++r.mismatches;
  }
  r.damage = rd.damage();
  return r;
}
std::uint64_t block_offset(int k) { return rec::kFileHeaderBytes + static_cast<std::uint64_t>(k) * kBlockBytes; }

}  // namespace

TEST(Recording, RoundTripKeepsEveryFrameAndTheHeader) {
  Fixture fx("rt");
  EXPECT_EQ(read_all(fx.path).size(), rec::kFileHeaderBytes + 15 * kBlockBytes + rec::kBlockHeaderBytes + 40 * kFrameBytes);
  RecordingReader rd(fx.path);
  const rec::FileHeader& h = rd.header();
  EXPECT_EQ(h.version, rec::kVersion);
  EXPECT_EQ(h.frame_rate_hz, 4000u);
  EXPECT_EQ(h.nav_rate_hz, 200u);
  EXPECT_EQ(h.max_frames_per_block, kPerBlock);
  EXPECT_EQ(h.fog_lsb_rad, fx.s.board.fog_lsb_rad);
  EXPECT_EQ(h.piga_lsb_mps, fx.s.board.piga_lsb_mps);
  EXPECT_EQ(h.piga_counter_bits, 24);
  EXPECT_EQ(h.encoder_bits, 23);
  EXPECT_EQ(h.scenario_digest, scenario_digest(fx.s));
  EXPECT_EQ(h.seed, 5u);
  EXPECT_DOUBLE_EQ(h.latitude_rad, fx.s.site.lat_deg * 3.14159265358979323846 / 180.0);
  EXPECT_EQ(h.compat_flags & rec::kCompatSynthetic, rec::kCompatSynthetic);
  const ReadResult r = read_back(fx, fx.path);
  ASSERT_EQ(r.index.size(), static_cast<std::size_t>(kFrames));
  for (int i = 0; i < kFrames; ++i) EXPECT_EQ(r.index[i], static_cast<std::uint64_t>(i));
  EXPECT_EQ(r.mismatches, 0);
  EXPECT_TRUE(r.damage.empty());
}

TEST(Recording, FlippedBitLosesOnlyItsBlockAndIsReportedWithOffset) {
  Fixture fx("flip");
  for (std::size_t where : {std::size_t{rec::kBlockHeaderBytes + 1000}, std::size_t{16} /*count field*/,
                            std::size_t{0} /*sync*/, std::size_t{21} /*crc*/}) {
    auto b = read_all(fx.path);
    b[block_offset(5) + where] ^= 0x10;
    const std::string p = fx.path + ".flip";
    write_all(p, b);
    const ReadResult r = read_back(fx, p);
    std::remove(p.c_str());
    ASSERT_EQ(r.damage.size(), 1u) << where;
    EXPECT_EQ(r.damage[0].kind, rec::DamageKind::kBadBlock);
    EXPECT_EQ(r.damage[0].begin_offset, block_offset(5));
    EXPECT_EQ(r.damage[0].end_offset, block_offset(6));
    EXPECT_EQ(r.damage[0].frames_lost, static_cast<std::uint64_t>(kPerBlock));
    EXPECT_EQ(r.index.size(), static_cast<std::size_t>(kFrames - kPerBlock));
    EXPECT_EQ(r.mismatches, 0);  // every frame delivered is the original at its index
    EXPECT_EQ(r.index[5 * kPerBlock - 1], static_cast<std::uint64_t>(5 * kPerBlock - 1));
    EXPECT_EQ(r.index[5 * kPerBlock], static_cast<std::uint64_t>(6 * kPerBlock));  // resynced after it
  }
}

TEST(Recording, TwoDamagedRangesAreBothReported) {
  Fixture fx("two");
  auto b = read_all(fx.path);
  b[block_offset(2) + 500] ^= 0x01;
  b[block_offset(9) + 3000] ^= 0x80;
  const std::string p = fx.path + ".two";
  write_all(p, b);
  const ReadResult r = read_back(fx, p);
  std::remove(p.c_str());
  ASSERT_EQ(r.damage.size(), 2u);
  EXPECT_EQ(r.damage[0].begin_offset, block_offset(2));
  EXPECT_EQ(r.damage[1].begin_offset, block_offset(9));
  EXPECT_EQ(r.index.size(), static_cast<std::size_t>(kFrames - 2 * kPerBlock));
  EXPECT_EQ(r.mismatches, 0);
}

TEST(Recording, CutTailIsReadUpToTheLastGoodBlock) {
  Fixture fx("cut");
  auto b = read_all(fx.path);
  const std::size_t cut = block_offset(10) + 777;
  b.resize(cut);
  const std::string p = fx.path + ".cut";
  write_all(p, b);
  const ReadResult r = read_back(fx, p);
  std::remove(p.c_str());
  EXPECT_EQ(r.index.size(), static_cast<std::size_t>(10 * kPerBlock));
  EXPECT_EQ(r.mismatches, 0);
  ASSERT_EQ(r.damage.size(), 1u);
  EXPECT_EQ(r.damage[0].kind, rec::DamageKind::kTruncated);
  EXPECT_EQ(r.damage[0].begin_offset, block_offset(10));
  EXPECT_EQ(r.damage[0].end_offset, cut);
  // Cut exactly at a block boundary: a clean (shorter) file, no damage.
  b.resize(block_offset(7));
  write_all(p, b);
  const ReadResult r2 = read_back(fx, p);
  std::remove(p.c_str());
  EXPECT_EQ(r2.index.size(), static_cast<std::size_t>(7 * kPerBlock));
  EXPECT_TRUE(r2.damage.empty());
}

TEST(Recording, InsertedJunkAndLostBlockAreLocated) {
  Fixture fx("junk");
  auto b = read_all(fx.path);
  std::vector<std::uint8_t> j = b;
  // 100 junk bytes (containing a fake sync marker) between blocks 3 and 4.
  std::vector<std::uint8_t> junk(100, 0xEE);
  junk[10] = 'R'; junk[11] = 'B'; junk[12] = 'L'; junk[13] = 'K';
  j.insert(j.begin() + static_cast<long>(block_offset(4)), junk.begin(), junk.end());
  const std::string p = fx.path + ".junk";
  write_all(p, j);
  ReadResult r = read_back(fx, p);
  ASSERT_EQ(r.damage.size(), 1u);
  EXPECT_EQ(r.damage[0].begin_offset, block_offset(4));
  EXPECT_EQ(r.damage[0].end_offset, block_offset(4) + 100);
  EXPECT_EQ(r.damage[0].frames_lost, 0u);
  EXPECT_EQ(r.index.size(), static_cast<std::size_t>(kFrames));
  EXPECT_EQ(r.mismatches, 0);
  // A whole block missing: indices jump, reported as a gap with the frames lost.
  std::vector<std::uint8_t> g = b;
  g.erase(g.begin() + static_cast<long>(block_offset(6)), g.begin() + static_cast<long>(block_offset(7)));
  write_all(p, g);
  r = read_back(fx, p);
  std::remove(p.c_str());
  ASSERT_EQ(r.damage.size(), 1u);
  EXPECT_EQ(r.damage[0].kind, rec::DamageKind::kGap);
  EXPECT_EQ(r.damage[0].begin_offset, block_offset(6));
  EXPECT_EQ(r.damage[0].frames_lost, static_cast<std::uint64_t>(kPerBlock));
  EXPECT_EQ(r.index.size(), static_cast<std::size_t>(kFrames - kPerBlock));
  EXPECT_EQ(r.mismatches, 0);
}

TEST(Recording, ForeignDamagedAndUnsupportedHeadersAreRefusedWithOffset) {
  Fixture fx("hdr");
  const std::string p = fx.path + ".hdr";
  auto expect_refused = [&](const std::vector<std::uint8_t>& bytes, const std::string& needle) {
    write_all(p, bytes);
    try {
      RecordingReader rd(p);
      ADD_FAILURE() << "accepted: " << needle;
    } catch (const RecordingError& e) {
      EXPECT_EQ(e.offset(), 0u);
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("offset 0"), std::string::npos) << e.what();
    }
  };
  const auto good = read_all(fx.path);
  std::vector<std::uint8_t> foreign(4096, 0);
  std::snprintf(reinterpret_cast<char*>(foreign.data()), foreign.size(), "PK\x03\x04 this is a zip file");
  expect_refused(foreign, "not a rins recording");
  auto dmg = good;
  dmg[40] ^= 0x04;  // piga_lsb byte
  expect_refused(dmg, "CRC");
  expect_refused(std::vector<std::uint8_t>(good.begin(), good.begin() + 50), "shorter");
  // A future file with an incompatible feature bit, and a different version (valid CRCs).
  rec::FileHeader h = make_header(fx.s, 1);
  std::vector<std::uint8_t> hb(rec::kFileHeaderBytes);
  h.incompat_flags = 1u << 3;
  rec::encode_file_header(h, hb.data());
  expect_refused(hb, "incompatible feature");
  h.incompat_flags = 0;
  h.version = 2;
  rec::encode_file_header(h, hb.data());
  expect_refused(hb, "version");
  // Unknown compatible flags are accepted.
  h.version = rec::kVersion;
  h.compat_flags = 0xFFFF0000u;
  rec::encode_file_header(h, hb.data());
  write_all(p, hb);
  EXPECT_NO_THROW(RecordingReader rd(p));
  std::remove(p.c_str());
  EXPECT_THROW(RecordingReader rd("/nonexistent/x.rec"), RecordingError);
}

// The firmware reader itself: static work buffer, memory byte source, no heap in the reader.
namespace {
struct Mem {
  const std::vector<std::uint8_t>* b;
};
std::size_t mem_read(void* ctx, std::uint64_t off, std::uint8_t* buf, std::size_t len) {
  const auto& v = *static_cast<Mem*>(ctx)->b;
  if (off >= v.size()) return 0;
  const std::size_t n = std::min<std::size_t>(len, v.size() - off);
  std::memcpy(buf, v.data() + off, n);
  return n;
}
std::uint8_t g_work[rec::kReaderWorkBytes];
}  // namespace

TEST(Recording, FirmwareBlockReaderOverMemory) {
  Fixture fx("fw");
  auto b = read_all(fx.path);
  b[block_offset(1) + 100] ^= 0x02;
  Mem m{&b};
  rec::BlockReader r(rec::ByteSource{&m, &mem_read}, g_work, sizeof g_work);
  rec::FileHeader h;
  ASSERT_EQ(r.open(&h), rec::HeaderStatus::kOk);
  int blocks = 0, damages = 0;
  std::uint64_t frames = 0;
  for (int guard = 0; guard < 100; ++guard) {
    const auto n = r.next();
    if (n == rec::BlockReader::Next::kEnd) break;
    if (n == rec::BlockReader::Next::kDamage) {
      ++damages;
      EXPECT_EQ(r.damage().begin_offset, block_offset(1));
      continue;
    }
    ++blocks;
    frames += r.frame_count();
    EXPECT_EQ(std::memcmp(r.frames(), fx.frames[r.first_frame_index()].data(), kFrameBytes), 0);
  }
  EXPECT_EQ(blocks, 15);
  EXPECT_EQ(damages, 1);
  EXPECT_EQ(frames, static_cast<std::uint64_t>(kFrames - kPerBlock));
  // Too small a work buffer is refused, not overrun.
  rec::BlockReader small(rec::ByteSource{&m, &mem_read}, g_work, 100);
  EXPECT_NE(small.open(&h), rec::HeaderStatus::kOk);
}

// The slicing-by-8 CRC-32 (common/crc32.cpp) against the plain bitwise definition, every length and
// alignment up to 300 bytes, and split updates.
TEST(Recording, Crc32MatchesBitwiseReference) {
  auto ref = [](const std::uint8_t* p, std::size_t n) {
    std::uint32_t c = 0xFFFFFFFFu;
    for (std::size_t i = 0; i < n; ++i) {
      c ^= p[i];
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? (0xEDB88320u ^ (c >> 1)) : (c >> 1);
    }
    return c ^ 0xFFFFFFFFu;
  };
  std::vector<std::uint8_t> buf(320);
  Rng r(9);
  for (auto& b : buf) b = static_cast<std::uint8_t>(r.next_u64());
  for (std::size_t off = 0; off < 8; ++off)
    for (std::size_t n = 0; n <= 300; ++n) ASSERT_EQ(crc32(buf.data() + off, n), ref(buf.data() + off, n)) << off << " " << n;
  EXPECT_EQ(crc32_update(crc32(buf.data(), 77), buf.data() + 77, 200), crc32(buf.data(), 277));
}
