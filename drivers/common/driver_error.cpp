#include "drivers/common/driver_error.h"

#include <cstring>

namespace ptzcal::drivers {

std::string Error::ToString() const {
  std::string s(drivers::ToString(code));
  s += ": ";
  s += message;
  if (sys_errno != 0) {
    s += " (";
    s += std::strerror(sys_errno);
    s += ")";
  }
  return s;
}

}  // namespace ptzcal::drivers
