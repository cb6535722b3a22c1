// Progress on stderr for the phases of a run: on a terminal a live line per phase (its elapsed
// time, a bar and an ETA where the phase reports how far it is, what step it is at), replaced by
// "phase: N s" when it ends; elsewhere (a log, a pipe) only that one line per phase. Quiet: none.
#pragma once

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>

namespace lightbake::cli {

class Progress {
 public:
  // `terminal`: whether stderr is one (a live line); `quiet`: print nothing.
  Progress(bool quiet, bool terminal);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // Starts a phase (ending the one before, if any).
  void begin(const std::string& phase);
  // How far the phase is, in [0, 1] (an ETA follows from it), and what it is doing now.
  void update(double fraction, const std::string& detail = {});
  void step(const std::string& detail);
  // Ends the phase, printing its line; returns its seconds. `seconds` < 0: measured here.
  double end(double seconds = -1.0);
  // A line of its own (a warning), below the live line rather than over it.
  void print(const std::string& line);
  // Seconds since the run began (construction).
  double total() const;
  std::chrono::steady_clock::time_point start() const { return runStart_; }
  bool terminal() const { return terminal_; }

 private:
  void draw();  // the live line; mutex held
  void clearLine();

  const bool quiet_, terminal_;
  const std::chrono::steady_clock::time_point runStart_ = std::chrono::steady_clock::now();
  std::mutex mutex_;
  std::condition_variable wake_;
  std::thread ticker_;
  bool stop_ = false, active_ = false;
  std::string phase_, detail_;
  double fraction_ = -1.0;
  std::chrono::steady_clock::time_point phaseStart_, updated_;  // the phase's, the last update's
  std::size_t drawn_ = 0;  // characters of the live line on screen
};

}  // namespace lightbake::cli
