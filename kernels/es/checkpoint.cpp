#include "es/checkpoint.hpp"

#include <fmt/format.h>

#include <xxhash.h>

#include <bit>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <type_traits>
#include <vector>

#include "evo/atomic_file.hpp"
#include "evo/hd.hpp"

namespace evo::es {
namespace {

constexpr std::size_t kHeaderBytes = 24;  // magic, version, reserved, file size
constexpr std::size_t kChecksumBytes = 8;

// Little-endian encoding of the checkpoint's numbers into a byte string.
class Writer {
 public:
  explicit Writer(std::size_t size) { out_.reserve(size); }

  template <class T>
  void put(T value) {
    static_assert(std::is_arithmetic_v<T> && (sizeof(T) == 4 || sizeof(T) == 8));
    using U = std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>;
    const U bits = std::bit_cast<U>(value);
    for (std::size_t b = 0; b < sizeof(U); ++b) out_.push_back(static_cast<char>((bits >> (8 * b)) & 0xFFu));
  }

  template <class T>
  void put_array(const std::vector<T>& values) {
    put(static_cast<std::uint64_t>(values.size()));
    if constexpr (std::endian::native == std::endian::little) {
      out_.append(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(T));
    } else {
      for (T v : values) put(v);
    }
  }

  std::string& bytes() { return out_; }

 private:
  std::string out_;
};

// Little-endian decoding, refusing to read past `end`.
class Reader {
 public:
  Reader(std::string_view bytes, std::size_t pos, std::size_t end) : bytes_(bytes), pos_(pos), end_(end) {}

  template <class T>
  bool get(T& value) {
    using U = std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>;
    if (end_ - pos_ < sizeof(U)) return false;
    U bits = 0;
    for (std::size_t b = 0; b < sizeof(U); ++b) {
      bits |= static_cast<U>(static_cast<unsigned char>(bytes_[pos_ + b])) << (8 * b);
    }
    pos_ += sizeof(U);
    value = std::bit_cast<T>(bits);
    return true;
  }

  // false, with `count` set, when the array would overrun the data
  template <class T>
  bool get_array(std::vector<T>& values, std::uint64_t& count) {
    count = 0;
    if (!get(count) || count > (end_ - pos_) / sizeof(T)) return false;
    values.resize(static_cast<std::size_t>(count));
    if constexpr (std::endian::native == std::endian::little) {
      std::memcpy(values.data(), bytes_.data() + pos_, values.size() * sizeof(T));
      pos_ += values.size() * sizeof(T);
    } else {
      for (T& v : values) get(v);
    }
    return true;
  }

  std::size_t pos() const { return pos_; }

 private:
  std::string_view bytes_;
  std::size_t pos_, end_;
};

std::string hex(std::uint64_t x) { return fmt::format("{:#018x}", x); }

// The scalar fields in file order, one by one (no struct padding reaches the file).
template <class S, class F>
void for_each_scalar(S& s, F f) {
  f(s.generation);
  f(s.champion.slot);
  f(s.champion.fitness);
  f(s.champion.generation);
  f(s.stats.generation);
  f(s.stats.evaluations);
  f(s.stats.max);
  f(s.stats.min);
  f(s.stats.mean);
  f(s.stats.std);
  f(s.stats.finite);
  f(s.stats.best_entry);
  f(s.stats.best_ever);
  f(s.stats.best_ever_generation);
}

// The codes of the strategies in the file (version 4 on), by code.
constexpr Strategy kStrategyCodes[] = {Strategy::kGa, Strategy::kOpenAiEs, Strategy::kPgpe};

std::uint32_t strategy_code(Strategy strategy) {
  std::uint32_t code = 0;
  while (kStrategyCodes[code] != strategy) ++code;
  return code;
}

// The arrays of a file of format `version` in file order, with their names.
template <class S, class F>
void for_each_array(S& s, std::uint32_t version, F f) {
  f("parent_slot", s.parent_slot);
  f("parent_fitness", s.parent_fitness);
  f("parent_genes", s.parent_genes);
  f("plan_a", s.plan_a);
  f("plan_b", s.plan_b);
  f("plan_cut", s.plan_cut);
  f("offspring_slot", s.offspring_slot);
  f("offspring_fitness", s.offspring_fitness);
  f("offspring_genes", s.offspring_genes);
  f("champion_genes", s.champion_genes);
  f("spare_slot", s.spare_slot);
  f("spare_genes", s.spare_genes);
  if (version < 4) return;
  f("center", s.center);
  f("stdev", s.stdev);
  f("velocity", s.velocity);
  f("adam_m", s.adam_m);
  f("adam_v", s.adam_v);
  if (version < 5) return;
  f("task_state", s.task_state);
}

// Version 4's scalars after the stats: the strategy's code and the centre's fitness.
constexpr std::size_t kStrategyScalarBytes = 8;

// 64-bit FNV-1a of `bytes`: version 2's checksum.
std::uint64_t fnv1a64(std::string_view bytes) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (char c : bytes) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ull;
  }
  return h;
}

std::uint64_t xxh3_64(std::string_view bytes) { return XXH3_64bits(bytes.data(), bytes.size()); }

// The checksum of a file of format `version` (kOldestCheckpointVersion on), and its name.
struct Checksum {
  std::uint64_t (*hash)(std::string_view);
  const char* name;
};
Checksum checksum_of(std::uint32_t version) {
  return version == 2 ? Checksum{fnv1a64, "FNV-1a 64"} : Checksum{xxh3_64, "XXH3-64"};
}

}  // namespace

std::string encode_checkpoint(const Snapshot& s) {
  // header, with the size known in advance
  std::size_t size = kHeaderBytes + kChecksumBytes + kStrategyScalarBytes;
  for_each_scalar(s, [&](const auto& v) { size += sizeof v; });
  for_each_array(s, kCheckpointVersion, [&](const char*, const auto& a) { size += 8 + a.size() * sizeof(a[0]); });
  Writer w(size);
  w.bytes().append(kCheckpointMagic, sizeof kCheckpointMagic);
  w.put(kCheckpointVersion);
  w.put(std::uint32_t{0});
  w.put(static_cast<std::uint64_t>(size));

  for_each_scalar(s, [&](const auto& v) { w.put(v); });
  w.put(strategy_code(s.strategy));
  w.put(s.stats.center_fitness);

  // arrays, then the checksum of everything before it
  for_each_array(s, kCheckpointVersion, [&](const char*, const auto& a) { w.put_array(a); });
  w.put(checksum_of(kCheckpointVersion).hash(w.bytes()));
  return std::move(w.bytes());
}

Expected<Snapshot> decode_checkpoint(std::string_view bytes, const std::string& name) {
  const auto refuse = [&](const std::string& what) { return invalid_argument("checkpoint " + name + " " + what); };
  const std::size_t n = bytes.size();

  // what the file is, and whether it is whole
  const std::size_t magic_bytes = n < sizeof kCheckpointMagic ? n : sizeof kCheckpointMagic;
  if (bytes.substr(0, magic_bytes) != std::string_view(kCheckpointMagic, magic_bytes)) {
    return refuse("is not an evo checkpoint: it does not start with \"EVOCKPT1\"");
  }
  if (n < kHeaderBytes + kChecksumBytes) {
    return refuse("is truncated: " + std::to_string(n) + " bytes, fewer than a checkpoint's header and checksum (" +
                  std::to_string(kHeaderBytes + kChecksumBytes) + ")");
  }
  Reader header(bytes, sizeof kCheckpointMagic, kHeaderBytes);
  std::uint32_t version = 0;
  std::uint32_t reserved = 0;
  std::uint64_t size = 0;
  header.get(version);
  header.get(reserved);
  header.get(size);
  if (version < kOldestCheckpointVersion || version > kCheckpointVersion) {
    return refuse("has format version " + std::to_string(version) + ", which this build does not read: must be " +
                  std::to_string(kOldestCheckpointVersion) + " to " + std::to_string(kCheckpointVersion));
  }
  if (n < size) {
    return refuse("is truncated: " + std::to_string(n) + " bytes of the " + std::to_string(size) +
                  " its header announces");
  }
  if (n > size) {
    return refuse("has " + std::to_string(n) + " bytes, more than the " + std::to_string(size) +
                  " its header announces");
  }
  std::uint64_t stored = 0;
  Reader(bytes, n - kChecksumBytes, n).get(stored);
  const Checksum checksum = checksum_of(version);
  const std::uint64_t computed = checksum.hash(bytes.substr(0, n - kChecksumBytes));
  if (stored != computed) {
    return refuse("is corrupt: its checksum is " + hex(stored) + " but its bytes hash to " + hex(computed) + " (" +
                  checksum.name + ", format version " + std::to_string(version) + ")");
  }

  // the snapshot
  Snapshot s;
  Reader r(bytes, kHeaderBytes, n - kChecksumBytes);
  bool scalars = true;
  for_each_scalar(s, [&](auto& v) { scalars = scalars && r.get(v); });
  s.stats.center_fitness = float_nan();  // versions 2 and 3: a GA job, which has no centre
  if (version >= 4) {
    std::uint32_t code = 0;
    scalars = scalars && r.get(code) && r.get(s.stats.center_fitness);
    if (scalars && code >= std::size(kStrategyCodes)) {
      return refuse("is malformed: its strategy code " + std::to_string(code) + " is none this build knows (0 to " +
                    std::to_string(std::size(kStrategyCodes) - 1) + ")");
    }
    s.strategy = kStrategyCodes[scalars ? code : 0];
  }
  if (!scalars) return refuse("is malformed: it ends inside its scalar fields");
  Status arrays = Status::ok();
  for_each_array(s, version, [&](const char* field, auto& a) {
    std::uint64_t count = 0;
    if (arrays.is_ok() && !r.get_array(a, count)) {
      arrays = refuse(std::string("is malformed: array ") + field + " of " + std::to_string(count) +
                      " elements runs past the end of the data");
    }
  });
  EVO_RETURN_IF_ERROR(arrays);
  if (r.pos() != n - kChecksumBytes) {
    return refuse("is malformed: " + std::to_string(n - kChecksumBytes - r.pos()) + " bytes follow its last array");
  }
  return s;
}

Status write_checkpoint(const std::string& path, const Snapshot& s) {
  return write_file_atomically(path, encode_checkpoint(s));
}

Expected<Snapshot> read_checkpoint(const std::string& path) {
  auto bytes = read_file(path);
  if (!bytes) return bytes.status();
  return decode_checkpoint(*bytes, path);
}

}  // namespace evo::es
