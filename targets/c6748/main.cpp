// The navigation board image (TI C6748): app::Firmware with the self-calibration plug-in over the
// register-level port hal/c6748. Boots the board, configures the firmware for the installation
// (installation.h: site, timeline, rotation path, sensor front end, filter noise model) and runs the
// main loop forever (hal::Cpu::wait_for_interrupt() never reports a shutdown on this board).
// Static objects only (no heap), built in main() with placement new (no static-initialisation-order
// dependence, no guard variables). Builds with TI's cl6x (toolchains/ti-c6000.cmake); the host
// compiles and links it against the stand-in registers of RINS_C6748_HOSTCHECK (never run).
#include <new>

#include "app/firmware.h"
#include "app/self_calibration.h"
#include "board_c6748.h"
#include "installation.h"

namespace {

alignas(rins::c6748::C6748Board) unsigned char g_board_mem[sizeof(rins::c6748::C6748Board)];
alignas(rins::app::SelfCalibration) unsigned char g_selfcal_mem[sizeof(rins::app::SelfCalibration)];
alignas(rins::app::Firmware) unsigned char g_fw_mem[sizeof(rins::app::Firmware)];

}  // namespace

int main() {
  rins::c6748::C6748Board* board = new (g_board_mem) rins::c6748::C6748Board();
  board->init();
  rins::app::SelfCalibration* selfcal = new (g_selfcal_mem) rins::app::SelfCalibration();
  selfcal->configure(rins::c6748::installation_selfcal_config());
  rins::app::Firmware* fw =
      new (g_fw_mem) rins::app::Firmware(board->board(), rins::c6748::installation_firmware_config(), selfcal);
  if (!fw->boot()) {
    // kFault: no FPGA or a bad configuration. Keep the CPU idle (the watchdog was not started, so
    // the board stays in this state for the service interface to inspect).
    for (;;) board->board().cpu.wait_for_interrupt();
  }
  fw->run();
  return 0;
}
