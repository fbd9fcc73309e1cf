// The report as a reader sees it: the HTML of a synthetic two-pass directory (report_fixture.h)
// rendered by headless Chromium (Debian package `chromium`, scripts/deps.sh). Without chromium the
// test fails. The screenshot is decoded (zlib) and must not be blank: a minimum share of
// non-background pixels, several distinct colours, and pixels of the plots' +-3 sigma band colour
// (so the PNGs were loaded and drawn, not only the text). The HTML must reference every group's
// PNG, and each must exist and be a real plot (decodes, several colours, band and curve pixels).
#include <gtest/gtest.h>

#include <zlib.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "report.h"
#include "report_fixture.h"

using namespace rins::host;
using namespace rins::host::testing;
namespace fs = std::filesystem;

namespace {

struct Image {
  int w = 0, h = 0;
  std::vector<std::uint8_t> rgb;  // 3 bytes per pixel, row-major
};

std::uint32_t be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
}

// Decodes an 8-bit, non-interlaced PNG of colour type 2 (RGB), 6 (RGBA) or 3 (palette); an error
// string names what is not supported or broken.
std::string decode_png(const fs::path& path, Image* img) {
  std::ifstream f(path, std::ios::binary);
  const std::vector<std::uint8_t> b((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  static const std::uint8_t sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (b.size() < 8 || !std::equal(sig, sig + 8, b.begin())) return "not a PNG";
  int depth = 0, ctype = 0, interlace = 0;
  std::vector<std::uint8_t> idat, palette;
  for (std::size_t p = 8; p + 12 <= b.size();) {
    const std::uint32_t len = be32(&b[p]);
    if (p + 12 + len > b.size()) return "truncated chunk";
    const std::string type(reinterpret_cast<const char*>(&b[p + 4]), 4);
    const std::uint8_t* data = &b[p + 8];
    if (type == "IHDR") {
      img->w = static_cast<int>(be32(data));
      img->h = static_cast<int>(be32(data + 4));
      depth = data[8];
      ctype = data[9];
      interlace = data[12];
    } else if (type == "PLTE") {
      palette.assign(data, data + len);
    } else if (type == "IDAT") {
      idat.insert(idat.end(), data, data + len);
    } else if (type == "IEND") {
      break;
    }
    p += 12 + len;
  }
  if (depth != 8 || interlace != 0 || (ctype != 2 && ctype != 6 && ctype != 3))
    return "unsupported PNG (depth " + std::to_string(depth) + ", colour type " + std::to_string(ctype) + ")";
  const int bpp = ctype == 6 ? 4 : (ctype == 2 ? 3 : 1);
  const std::size_t stride = static_cast<std::size_t>(img->w) * bpp;
  std::vector<std::uint8_t> raw((stride + 1) * static_cast<std::size_t>(img->h));
  uLongf n = raw.size();
  if (uncompress(raw.data(), &n, idat.data(), idat.size()) != Z_OK || n != raw.size()) return "bad image data";
  std::vector<std::uint8_t> px(stride * static_cast<std::size_t>(img->h));
  for (int y = 0; y < img->h; ++y) {  // undo the per-row filters
    const std::uint8_t ft = raw[static_cast<std::size_t>(y) * (stride + 1)];
    const std::uint8_t* in = &raw[static_cast<std::size_t>(y) * (stride + 1) + 1];
    std::uint8_t* out = &px[static_cast<std::size_t>(y) * stride];
    const std::uint8_t* up = y > 0 ? out - stride : nullptr;
    for (std::size_t x = 0; x < stride; ++x) {
      const int a = x >= static_cast<std::size_t>(bpp) ? out[x - bpp] : 0, u = up ? up[x] : 0;
      const int c = (up && x >= static_cast<std::size_t>(bpp)) ? up[x - bpp] : 0;
      int pred = 0;
      if (ft == 1) pred = a;
      else if (ft == 2) pred = u;
      else if (ft == 3) pred = (a + u) / 2;
      else if (ft == 4) {
        const int pa = std::abs(u - c), pb = std::abs(a - c), pc = std::abs(a + u - 2 * c);
        pred = (pa <= pb && pa <= pc) ? a : (pb <= pc ? u : c);
      } else if (ft != 0) {
        return "bad filter type";
      }
      out[x] = static_cast<std::uint8_t>(in[x] + pred);
    }
  }
  img->rgb.resize(static_cast<std::size_t>(img->w) * img->h * 3);
  for (std::size_t i = 0; i < static_cast<std::size_t>(img->w) * img->h; ++i) {
    const std::uint8_t* s = ctype == 3 ? &palette.at(3u * px[i]) : &px[i * bpp];
    for (int k = 0; k < 3; ++k) img->rgb[i * 3 + k] = s[k];
  }
  return "";
}

struct PixelStats {
  double non_background = 0;  // share of pixels not the background (white)
  std::size_t colours = 0;    // distinct colours (RGB quantised to 4 bits per channel)
  std::size_t band = 0;       // pixels of the +-3 sigma band fill on white (#4a90d9 at 25 %)
  std::size_t curve = 0;      // pixels of the dark-blue curve colour (#1f3b73)
};

PixelStats stats(const Image& im) {
  PixelStats s;
  std::set<int> q;
  std::size_t bg = 0;
  const std::size_t n = static_cast<std::size_t>(im.w) * im.h;
  auto near = [](const std::uint8_t* p, int r, int g, int b, int tol) {
    return std::abs(p[0] - r) <= tol && std::abs(p[1] - g) <= tol && std::abs(p[2] - b) <= tol;
  };
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* p = &im.rgb[i * 3];
    if (p[0] >= 250 && p[1] >= 250 && p[2] >= 250) ++bg;
    q.insert((p[0] >> 4) << 8 | (p[1] >> 4) << 4 | (p[2] >> 4));
    if (near(p, 210, 227, 246, 6)) ++s.band;
    if (near(p, 31, 59, 115, 12)) ++s.curve;
  }
  s.non_background = 1.0 - static_cast<double>(bg) / static_cast<double>(n);
  s.colours = q.size();
  return s;
}

}  // namespace

TEST(ReportBrowser, RendersInHeadlessChromium) {
  const fs::path d = make_report_dir(true, "browser");
  ReportOptions o;
  o.dir = d.string();
  const ReportSummary s = write_report(o);
  // The HTML references every group's PNG; each exists and is a real plot.
  std::ifstream hf(s.html_path);
  std::stringstream hs;
  hs << hf.rdbuf();
  const std::string html = hs.str();
  for (const ReportGroup& g : report_groups()) {
    const std::string ref = "<img src='report_png/" + g.id + ".png'";
    EXPECT_NE(html.find(ref), std::string::npos) << ref;
    const fs::path png = d / "report_png" / (g.id + ".png");
    ASSERT_TRUE(fs::exists(png)) << png;
    Image im;
    ASSERT_EQ(decode_png(png, &im), "") << png;
    EXPECT_EQ(im.w, 1300) << png;
    const PixelStats ps = stats(im);
    EXPECT_GT(ps.colours, 20u) << png;
    EXPECT_GT(ps.band, 20000u) << png;  // the band covers a large part of every error panel
    EXPECT_GT(ps.curve, 500u) << png;
  }

  const std::string chromium = RINS_CHROMIUM;
  const fs::path profile = d / "chromium-profile", shot = d / "screenshot.png", log = d / "chromium.log";
  fs::create_directories(profile);
  const std::string cmd = "timeout 120 " + chromium +
                          " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run"
                          " --disable-background-networking --disable-component-update --disable-sync"
                          " --user-data-dir=" + profile.string() + " --screenshot=" + shot.string() +
                          " --window-size=1400,2400 file://" + fs::absolute(s.html_path).string() + " >" +
                          log.string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  ASSERT_EQ(rc, 0) << "chromium failed (install it: apt-get install chromium, scripts/deps.sh): " << cmd;
  ASSERT_TRUE(fs::exists(shot)) << "no screenshot written; see " << log;
  Image im;
  ASSERT_EQ(decode_png(shot, &im), "") << shot;
  EXPECT_EQ(im.w, 1400);
  EXPECT_EQ(im.h, 2400);
  const PixelStats ps = stats(im);
  std::printf("screenshot: %.3f non-background, %zu colours, %zu band pixels, %zu curve pixels\n", ps.non_background,
              ps.colours, ps.band, ps.curve);
  // Measured on this page: 0.18 non-background, 135 colours, 252,000 band and 2,200 curve pixels; the
  // same page with its PNGs missing (text and tables only): 0.10, 60, 150 and 0.
  EXPECT_GT(ps.non_background, 0.13) << "screenshot (nearly) blank";
  EXPECT_GT(ps.colours, 90u);
  EXPECT_GT(ps.band, 100000u) << "no plot drawn in the screenshot";
  EXPECT_GT(ps.curve, 1000u);
  fs::remove_all(d);
}
