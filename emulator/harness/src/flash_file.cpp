#include "emu/flash_file.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <system_error>

#include "emu/harness.h"

namespace rins::emu {

std::vector<std::uint8_t> load_flash_file(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec && ec != std::errc::no_such_file_or_directory)
    throw HarnessInputError("--flash " + path + ": cannot access (" + ec.message() + ")");
  if (!fs::exists(st)) {
    const fs::path dir = fs::path(path).parent_path();
    if (!dir.empty() && !fs::is_directory(dir, ec))
      throw HarnessInputError("--flash " + path + ": directory " + dir.string() + " does not exist");
    return {};
  }
  if (!fs::is_regular_file(st)) throw HarnessInputError("--flash " + path + ": not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw HarnessInputError("--flash " + path + ": cannot open for reading");
  std::vector<std::uint8_t> img((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw HarnessInputError("--flash " + path + ": read error");
  const std::size_t want = make_board_flash().raw().size();
  const hal_emu::BoardConfig bc;
  const std::size_t v1 = static_cast<std::size_t>(hal_emu::kFlashSectorsV1) * bc.flash_sector_size;
  if (img.size() == v1 && v1 < want) img.resize(want, 0xFF);  // the first board's layout: extended
  if (img.size() != want)
    throw HarnessInputError("--flash " + path + ": size " + std::to_string(img.size()) +
                            " bytes is not the board's flash size " + std::to_string(want) + " bytes");
  return img;
}

void save_flash_file(const std::string& path, const std::vector<std::uint8_t>& image) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream o(tmp, std::ios::binary | std::ios::trunc);
    if (!o) throw std::runtime_error("--flash " + path + ": cannot write " + tmp);
    o.write(reinterpret_cast<const char*>(image.data()), static_cast<std::streamsize>(image.size()));
    o.flush();
    if (!o) {
      std::remove(tmp.c_str());
      throw std::runtime_error("--flash " + path + ": write failed");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw std::runtime_error("--flash " + path + ": cannot replace (" + ec.message() + ")");
  }
}

}  // namespace rins::emu
