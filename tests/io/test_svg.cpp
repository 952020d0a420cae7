#include <dpa/io/svg.hpp>

#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>

// The file's own namespace: the layer's test files compile as one translation unit.
namespace test_svg {

namespace svg = dpa::io::svg;

TEST_CASE("Numbers and colours are written compactly; bad numbers are refused", "[svg]") {
  CHECK(svg::number(12) == "12");
  CHECK(svg::number(0.5) == "0.5");
  CHECK(svg::number(-0.0) == "0");
  CHECK(svg::number(1.0 / 3) == "0.3333333333333333");
  CHECK_THROWS_AS(svg::number(std::nan("")), dpa::Error);
  CHECK(svg::rgb(255, 0, 16) == "#ff0010");
  CHECK(svg::rgb(300, -1, 0) == "#ff0000");
  CHECK(svg::escape("a<b & \"c\"") == "a&lt;b &amp; &quot;c&quot;");
}

TEST_CASE("A document nests shapes, groups and text, escaping what it writes", "[svg]") {
  svg::Document doc(100, 50);
  doc.background("#000000");
  auto& g = doc.add(svg::group()).id("walls").opacity(0.5);
  g.add(svg::rect(1, 2, 3, 4).fill("red"));
  g.add(svg::line(0, 0, 10, 10).stroke("blue", 2));
  g.add(svg::circle(5, 5, 1.5));
  std::vector<svg::Point> pts{{0, 0}, {1, 2.5}};
  g.add(svg::polyline(pts).stroke("green"));
  doc.add(svg::text(10, 20, "x < y & z", 10, "middle")).title("tip");
  auto s = doc.str();
  CHECK(s.rfind("<?xml", 0) == 0);
  CHECK(s.find("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"100\" height=\"50\" viewBox=\"0 0 100 50\">") !=
        std::string::npos);
  CHECK(s.find("<g id=\"walls\" opacity=\"0.5\">") != std::string::npos);
  CHECK(s.find("<rect x=\"1\" y=\"2\" width=\"3\" height=\"4\" fill=\"red\"/>") != std::string::npos);
  CHECK(s.find("stroke=\"blue\" stroke-width=\"2\"") != std::string::npos);
  CHECK(s.find("points=\"0,0 1,2.5\"") != std::string::npos);
  CHECK(s.find(">x &lt; y &amp; z\n") != std::string::npos);
  CHECK(s.find("<title>tip</title>") != std::string::npos);
  CHECK(s.find("text-anchor=\"middle\"") != std::string::npos);
  // Every opened tag is closed.
  auto count = [&](const std::string& needle) {
    std::size_t n = 0;
    for (auto p = s.find(needle); p != std::string::npos; p = s.find(needle, p + 1)) ++n;
    return n;
  };
  CHECK(count("<g") == count("</g>"));
  CHECK(count("<svg") == count("</svg>"));
}

TEST_CASE("Attributes are replaced, not duplicated; copies are deep", "[svg]") {
  auto r = svg::rect(0, 0, 1, 1).fill("red").fill("blue");
  REQUIRE(r.find_attr("fill"));
  CHECK(*r.find_attr("fill") == "blue");
  auto g = svg::group();
  g.add(svg::circle(0, 0, 1));
  auto copy = g;
  copy.child(0).fill("green");
  CHECK(g.child(0).find_attr("fill") == nullptr);
  CHECK(copy.child_count() == 1);
}

TEST_CASE("SMIL animation and set elements", "[svg]") {
  auto r = svg::rect(0, 0, 10, 10);
  r.animate({.attribute = "x", .values = {"0", "5", "10"}, .duration = 2.5, .discrete = true});
  r.set("fill", "red", 1.5);
  std::string s;
  r.write(s);
  CHECK(s.find("<animate attributeName=\"x\" values=\"0;5;10\" dur=\"2.5s\" calcMode=\"discrete\" "
               "repeatCount=\"indefinite\"/>") != std::string::npos);
  CHECK(s.find("<set attributeName=\"fill\" to=\"red\" begin=\"1.5s\" fill=\"freeze\"/>") != std::string::npos);
  CHECK_THROWS_AS(r.animate({.attribute = "y", .values = {}}), dpa::Error);
  CHECK_THROWS_AS(r.animate({.attribute = "y", .values = {"1"}, .duration = 0}), dpa::Error);
  CHECK_THROWS_AS(r.animate({.attribute = "y", .values = {"1", "2"}, .key_times = {0}}), dpa::Error);
  CHECK_THROWS_AS(svg::Document(0, 10), dpa::Error);
}

TEST_CASE("save writes the document atomically and replaces an old file", "[svg]") {
  auto dir = std::filesystem::temp_directory_path() / "dpa_tests_svg";
  std::filesystem::create_directories(dir);
  auto file = dir / "picture.svg";
  svg::Document a(10, 10);
  a.add(svg::circle(5, 5, 2));
  a.save(file);
  svg::Document b(20, 20);
  b.save(file);
  std::ifstream in(file);
  std::stringstream text;
  text << in.rdbuf();
  CHECK(text.str() == b.str());
  CHECK_FALSE(std::filesystem::exists(dir / "picture.svg.tmp"));
  CHECK_THROWS_AS(a.save(dir / "missing" / "x.svg"), dpa::Error);
  std::filesystem::remove_all(dir);
}

}  // namespace test_svg
