// Flash image files of the emulated board (rins-emu run/calibrate/hil --flash FILE): the whole
// flash, hal_emu::BoardConfig geometry, loaded at the first boot and written back at the end.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace rins::emu {

// FILE absent: empty (an erased flash; its directory must exist so it can be written at the end).
// Present: a readable regular file of exactly the board's flash size. Throws HarnessInputError
// naming "--flash FILE" otherwise.
std::vector<std::uint8_t> load_flash_file(const std::string& path);
// Writes PATH.tmp and renames it over PATH (a failed write leaves the old file); throws
// std::runtime_error naming the file.
void save_flash_file(const std::string& path, const std::vector<std::uint8_t>& image);

}  // namespace rins::emu
