#include <dpa/io/progress.hpp>

#include <cstdio>
#include <string>

#include <catch2/catch.hpp>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_progress {

namespace {

// Everything written to a temporary stream (which is not a terminal).
struct Capture {
  std::FILE* file = std::tmpfile();
  ~Capture() { std::fclose(file); }
  std::string text() const {
    std::fflush(file);
    std::rewind(file);
    std::string out;
    char buffer[512];
    while (std::size_t n = std::fread(buffer, 1, sizeof buffer, file)) out.append(buffer, n);
    return out;
  }
};

int count(const std::string& text, const std::string& what) {
  int n = 0;
  for (auto p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

}  // namespace

TEST_CASE("Durations print compactly", "[progress]") {
  CHECK(dpa::io::format_duration(0) == "0s");
  CHECK(dpa::io::format_duration(42.4) == "42s");
  CHECK(dpa::io::format_duration(187) == "3m07s");
  CHECK(dpa::io::format_duration(3720) == "1h02m");
  CHECK(dpa::io::format_duration(std::nan("")) == "--");
  CHECK(dpa::io::format_duration(-1) == "--");
}

TEST_CASE("On a non-terminal the progress prints plain lines, rate-limited, with the final one", "[progress]") {
  Capture out;
  double now = 0;
  {
    dpa::io::Progress p(10, "grid", out.file, {.line_interval = 5, .clock = [&] { return now; }});
    REQUIRE(p.mode() == dpa::io::Progress::Mode::lines);
    for (int i = 0; i < 10; ++i) {
      now += 2;  // one unit every 2 s: a line every third unit, plus the last
      p.advance(1, fmt::format("run {}", i));
    }
    CHECK(p.done() == 10);
  }
  const auto text = out.text();
  CHECK(text.find('\r') == std::string::npos);
  CHECK(text.find("\033[") == std::string::npos);
  CHECK(count(text, "\n") == 4);  // at 6 s, 12 s, 18 s and the last unit (20 s)
  CHECK(text.find("grid 3/10 (30%) elapsed 6s eta 14s | run 2\n") != std::string::npos);
  CHECK(text.find("grid 10/10 (100%) elapsed 20s eta 0s | run 9\n") != std::string::npos);
}

TEST_CASE("The bar redraws one line with an ETA that ignores skipped work", "[progress]") {
  Capture out;
  double now = 100;
  {
    dpa::io::Progress p(8, "x", out.file,
                        {.mode = dpa::io::Progress::Mode::bar, .width = 8, .clock = [&] { return now; }});
    p.skip(4);  // resumed: half was done before
    CHECK(std::isnan(p.eta()));
    now += 10;
    p.advance(2);
    CHECK(p.eta() == Approx(10.0));  // 2 units in 10 s, 2 left
    p.message("warning: something");
  }
  const auto text = out.text();
  CHECK(text.find("\r\033[K[######..] x 6/8 (75%) elapsed 10s eta 10s") != std::string::npos);
  CHECK(text.find("warning: something\n") != std::string::npos);
  CHECK(text.back() == '\n');  // finish() ends the bar's line
}

TEST_CASE("Quiet progress writes nothing; bad settings are refused", "[progress]") {
  Capture out;
  {
    dpa::io::Progress p(3, "q", out.file, {.mode = dpa::io::Progress::Mode::quiet});
    p.advance(3);
    p.message("hidden");
  }
  CHECK(out.text().empty());
  CHECK_THROWS_AS(dpa::io::Progress(-1, "bad", nullptr), dpa::Error);
  CHECK_THROWS_WITH(dpa::io::Progress(1, "bad", nullptr, {.width = 0}), Catch::Contains("width"));
}

}  // namespace test_progress
