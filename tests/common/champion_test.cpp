#include "evo/champion.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "evo/atomic_file.hpp"

namespace evo {
namespace {

std::filesystem::path temp_dir() {
  char tmpl[] = "/tmp/evo_champion_test_XXXXXX";
  return mkdtemp(tmpl);
}

TEST(Champion, RoundTripsEveryBit) {
  const auto dir = temp_dir();
  ChampionRecord r;
  r.spec.task = "rastrigin";
  r.spec.dimensions = 5;
  r.spec.seed = 0xFFFFFFFFFFFFFFFFull;  // largest seed survives JSON
  r.spec.lower = -1.0f;
  r.backend = "cuda";
  r.generation = 123;
  r.fitness = -1.0f / 3.0f;
  r.genes = {0.1f, -1e-38f, 3.4e38f, 1.0f / 7.0f, -0.0f};
  const std::string path = dir / "c.json";
  ASSERT_TRUE(write_file_atomically(path, format_champion(r, *compile_job(r.spec))).is_ok());
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  const auto back = read_champion(path);
  ASSERT_TRUE(back) << back.status().message();
  EXPECT_EQ(back->spec.task, "rastrigin");
  EXPECT_EQ(back->spec.seed, r.spec.seed);
  EXPECT_EQ(back->spec.lower, -1.0f);
  EXPECT_FALSE(back->spec.upper.has_value());
  EXPECT_EQ(back->generation, 123);
  EXPECT_EQ(std::memcmp(&back->fitness, &r.fitness, sizeof(float)), 0);
  ASSERT_EQ(back->genes.size(), r.genes.size());
  EXPECT_EQ(std::memcmp(back->genes.data(), r.genes.data(), r.genes.size() * sizeof(float)), 0);
  std::filesystem::remove_all(dir);
}

TEST(Champion, RejectsForeignAndInconsistentFiles) {
  const auto dir = temp_dir();
  const std::string path = dir / "bad.json";
  std::ofstream(path) << R"({"format": "something.else", "version": 1})";
  EXPECT_NE(read_champion(path).status().message().find("format"), std::string::npos);
  std::ofstream(path) << R"({"format": "evo.champion", "version": 99})";
  EXPECT_NE(read_champion(path).status().message().find("version = 99"), std::string::npos);
  std::ofstream(path) << "not json";
  EXPECT_EQ(read_champion(path).status().code(), StatusCode::kInvalidArgument);
  EXPECT_FALSE(read_champion((dir / "missing.json").string()));
  // an unknown name in an enum-valued field is refused, not read as the default
  ChampionRecord r;
  r.spec.dimensions = 2;
  r.backend = "cpu";
  r.genes = {0.5f, 0.25f};
  std::string text = format_champion(r, *compile_job(r.spec));
  const auto at = text.find("\"minmax\"");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 8, "\"tournament\"");
  const auto refused = parse_champion(text, "edited");
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.status().message().find("job.es.shaping = \"tournament\""), std::string::npos)
      << refused.status().message();
  EXPECT_NE(refused.status().message().find("minmax, rank"), std::string::npos) << refused.status().message();
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace evo
