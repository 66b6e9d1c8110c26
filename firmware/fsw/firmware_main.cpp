// flexarm_firmware: the flight computer's process (fsw/firmware_app.hpp).

#include "fsw/firmware_app.hpp"

int main(int argc, char** argv) {
  flexarm::FirmwareArgs args;
  const int code = flexarm::parse_firmware_args(argc, argv, args);
  return code >= 0 ? code : flexarm::run_firmware(args);
}
