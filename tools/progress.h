// A progress line for long work: a bar with rate and ETA redrawn in place on a terminal, plain
// periodic lines (every 10 % or 30 s) when stderr is a file or pipe (CI logs, cluster jobs).
#pragma once

#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

namespace palsim::cli {

class ProgressBar {
 public:
  ProgressBar(std::string label, std::string unit) : label_(std::move(label)), unit_(std::move(unit)) {
    tty_ = isatty(fileno(stderr)) != 0;
  }

  /// done of total items after elapsed_s seconds.
  void update(std::int64_t done, std::int64_t total, double elapsed_s) {
    const double rate = elapsed_s > 0 ? double(done) / elapsed_s : 0;
    const double eta = rate > 0 ? double(total - done) / rate : 0;
    const double frac = total > 0 ? double(done) / double(total) : 1;
    const std::string speed = rateText(rate);
    if (tty_) {
      const int width = 30, fill = int(frac * width + 0.5);
      std::fprintf(stderr, "\r%s [%s%s] %lld/%lld %s  %s  ETA %s ", label_.c_str(), std::string(fill, '#').c_str(),
                   std::string(width - fill, '.').c_str(), (long long)done, (long long)total, unit_.c_str(),
                   speed.c_str(), clock(eta).c_str());
      if (done == total) std::fputc('\n', stderr);
      std::fflush(stderr);
      return;
    }
    const int decile = int(frac * 10);
    if (done == total || decile > last_decile_ || elapsed_s - last_print_s_ >= 30) {
      last_decile_ = decile;
      last_print_s_ = elapsed_s;
      std::fprintf(stderr, "%s: %lld/%lld %s (%.0f %%), %s, elapsed %s, ETA %s\n", label_.c_str(), (long long)done,
                   (long long)total, unit_.c_str(), 100 * frac, speed.c_str(), clock(elapsed_s).c_str(),
                   clock(eta).c_str());
    }
  }

 private:
  // Items a second, or a minute or an hour when fewer (an experiment's runs: "3.2 runs/min").
  std::string rateText(double rate) const {
    char buf[64];
    if (rate >= 1 || rate <= 0)
      std::snprintf(buf, sizeof buf, "%.1f %s/s", rate, unit_.c_str());
    else if (rate * 60 >= 1)
      std::snprintf(buf, sizeof buf, "%.1f %s/min", rate * 60, unit_.c_str());
    else
      std::snprintf(buf, sizeof buf, "%.1f %s/h", rate * 3600, unit_.c_str());
    return buf;
  }
  static std::string clock(double s) {
    const long t = long(s + 0.5);
    char buf[32];
    if (t >= 3600)
      std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, t / 60 % 60, t % 60);
    else
      std::snprintf(buf, sizeof buf, "%ld:%02ld", t / 60, t % 60);
    return buf;
  }
  std::string label_, unit_;
  bool tty_ = false;
  int last_decile_ = -1;
  double last_print_s_ = 0;
};

}  // namespace palsim::cli
