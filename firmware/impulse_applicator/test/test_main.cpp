/**
 * @file test_main.cpp
 * Runs every registered host test and shared helpers of the fakes.
 */
#include "test_util.h"
#include <cstring>

int g_checks = 0, g_failures = 0;

namespace {
struct Entry {
  const char* name;
  TestFn fn;
};
std::vector<Entry>& registry() {
  static std::vector<Entry> r;
  return r;
}
}  // namespace

TestReg::TestReg(const char* name, TestFn fn) { registry().push_back(Entry{name, fn}); }

std::string verified_payload(const std::string& line) {
  size_t star = line.rfind('*');
  if (star == std::string::npos || line.size() != star + 5) return "";
  unsigned want = 0;
  if (std::sscanf(line.c_str() + star + 1, "%4X", &want) != 1) return "";
  if (ia::crc16(line.data(), (uint16_t)star) != want) return "";
  return line.substr(0, star);
}

std::string field(const std::string& payload, const std::string& key) {
  std::string pat = " " + key + "=";
  size_t p = payload.find(pat);
  if (p == std::string::npos) return "";
  p += pat.size();
  size_t e = payload.find(' ', p);
  return payload.substr(p, e == std::string::npos ? std::string::npos : e - p);
}

int main() {
  int failed_tests = 0;
  for (const Entry& e : registry()) {
    int before = g_failures;
    e.fn();
    bool ok = g_failures == before;
    if (!ok) ++failed_tests;
    std::printf("%s %s\n", ok ? "PASS" : "FAIL", e.name);
  }
  std::printf("host tests: %zu tests, %d checks, %d failed checks, %d failed tests\n", registry().size(), g_checks,
              g_failures, failed_tests);
  return g_failures ? 1 : 0;
}
