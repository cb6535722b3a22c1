#include "progress.h"

#include <cstdio>

#include <fmt/format.h>

namespace lightbake::cli {
namespace {

constexpr auto kRedraw = std::chrono::milliseconds(250);
constexpr int kBarWidth = 24;  // characters

double since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace

Progress::Progress(bool quiet, bool terminal) : quiet_(quiet), terminal_(terminal && !quiet) {
  if (!terminal_) return;
  ticker_ = std::thread([this] {
    std::unique_lock<std::mutex> lock(mutex_);
    while (!stop_) {
      wake_.wait_for(lock, kRedraw);
      if (!stop_ && active_) draw();
    }
  });
}

Progress::~Progress() {
  if (ticker_.joinable()) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
      clearLine();
    }
    wake_.notify_all();
    ticker_.join();
  }
}

void Progress::begin(const std::string& phase) {
  if (active_) end();
  std::lock_guard<std::mutex> lock(mutex_);
  phase_ = phase;
  detail_.clear();
  fraction_ = -1.0;
  phaseStart_ = std::chrono::steady_clock::now();
  active_ = true;
  if (terminal_) draw();
}

void Progress::update(double fraction, const std::string& detail) {
  std::lock_guard<std::mutex> lock(mutex_);
  fraction_ = fraction;
  detail_ = detail;
  updated_ = std::chrono::steady_clock::now();
  if (terminal_) draw();
}

void Progress::step(const std::string& detail) {
  std::lock_guard<std::mutex> lock(mutex_);
  detail_ = detail;
  if (terminal_) draw();
}

double Progress::end(double seconds) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!active_) return 0.0;
  active_ = false;
  const double s = seconds >= 0 ? seconds : since(phaseStart_);
  if (quiet_) return s;
  clearLine();
  std::fprintf(stderr, "%s: %.2f s\n", phase_.c_str(), s);
  return s;
}

void Progress::print(const std::string& line) {
  std::lock_guard<std::mutex> lock(mutex_);
  clearLine();
  std::fprintf(stderr, "%s\n", line.c_str());
  if (terminal_ && active_) draw();
}

double Progress::total() const {
  return since(runStart_);
}

void Progress::draw() {
  const double elapsed = since(phaseStart_);
  std::string line = phase_;
  if (fraction_ >= 0) {
    const double f = fraction_ < 1 ? fraction_ : 1.0;
    const int filled = static_cast<int>(f * kBarWidth + 0.5);
    line += fmt::format(" [{:<{}}] {:3.0f}%", std::string(static_cast<std::size_t>(filled), '#'),
                        kBarWidth, 100.0 * f);
  }
  if (!detail_.empty()) line += "  " + detail_;
  line += fmt::format("  {:.1f} s", elapsed);
  // The rate up to the last report, counted down since.
  if (fraction_ > 0 && fraction_ < 1) {
    const double atUpdate = std::chrono::duration<double>(updated_ - phaseStart_).count();
    const double eta = atUpdate * (1.0 - fraction_) / fraction_ - since(updated_);
    line += fmt::format(", ETA {:.1f} s", eta > 0 ? eta : 0.0);
  }
  const std::size_t shown = line.size();
  if (shown < drawn_) line.append(drawn_ - shown, ' ');
  std::fprintf(stderr, "\r%s", line.c_str());
  std::fflush(stderr);
  drawn_ = shown;
}

void Progress::clearLine() {
  if (!terminal_ || drawn_ == 0) return;
  std::fprintf(stderr, "\r%s\r", std::string(drawn_, ' ').c_str());
  drawn_ = 0;
}

}  // namespace lightbake::cli
