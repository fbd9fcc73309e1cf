#include "link/dev_key.h"

#include "link/sha256.h"

namespace rins {
namespace link {

void development_key(std::uint8_t out[kDevKeyBytes]) {
  static const char kText[] = "rins development link key v1";
  Sha256::hash(kText, sizeof kText - 1, out);
}

bool is_development_key(const std::uint8_t* key, std::size_t key_len) {
  if (key_len != kDevKeyBytes) return false;
  std::uint8_t dev[kDevKeyBytes];
  development_key(dev);
  return equal_ct(dev, key, kDevKeyBytes);
}

}  // namespace link
}  // namespace rins
