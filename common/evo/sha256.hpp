// SHA-256 digests for files that cross the wire (champion downloads).
#pragma once

#include <string>
#include <string_view>

namespace evo {

// The SHA-256 digest of `bytes`, as 64 lower-case hex digits.
std::string sha256_hex(std::string_view bytes);

}  // namespace evo
