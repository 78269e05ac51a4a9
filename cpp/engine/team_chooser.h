#pragma once
//! How many OS threads run the engine's workers, chosen from measured speed.
//!
//! Why: on a machine whose cores are busy with other processes, the workers' barriers wait for
//! descheduled threads and a two-thread run can be a hundred times slower than one thread. The
//! physics never depends on this choice: the work is split among a fixed number of workers, and
//! a thread runs several workers' shares in worker order when there are fewer threads (see
//! Team in step_loop.cc). So the engine may switch freely and the results stay bitwise the
//! same. Steps run in chunks; each chunk's wall time per step is recorded for the team size
//! used, and every so often a (shorter) chunk tries the other size.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace tumbler {

class TeamChooser {
  public:
    static constexpr std::int64_t kChunk = 1000;  //!< steps per chunk
    static constexpr std::int64_t kProbe = 100;   //!< steps of a chunk that tries the other size
    static constexpr int kFirstInterval = 8;      //!< chunks between tries, at first
    static constexpr int kLongestInterval = 512;  //!< and at most (it doubles each time)

    //! workers: the number of workers (the most threads that can be useful); adaptive: false
    //! keeps the whole team.
    void reset(int workers, bool adaptive) {
        workers_ = std::max(1, workers);
        adaptive_ = adaptive;
        current_ = team_ = workers_;
        seconds_per_step_[0] = seconds_per_step_[1] = std::numeric_limits<double>::quiet_NaN();
        interval_ = kFirstInterval;
        until_probe_ = 1;  // after one chunk, try one thread: does the team pay off here?
        done_steps_ = 0;
        done_seconds_ = 0.0;
    }
    int workers() const { return workers_; }

    //! Team size for the next steps, and how many (at most `remaining`). A chunk may be run
    //! in several pieces (each call of Engine::step is at most `remaining` steps long).
    int next(std::int64_t remaining, std::int64_t* steps) {
        if (done_steps_ == 0) {  // a new chunk
            probing_ = adaptive_ && workers_ > 1 && until_probe_ <= 0;
            team_ = probing_ ? other(current_) : current_;
        }
        *steps = std::min(remaining, (probing_ ? kProbe : kChunk) - done_steps_);
        return team_;
    }
    //! Report the wall time of steps run with the team size next() gave.
    void record(std::int64_t steps, double seconds) {
        done_steps_ += steps;
        done_seconds_ += seconds;
        if (done_steps_ < (probing_ ? kProbe : kChunk)) return;
        seconds_per_step_[slot(team_)] = done_seconds_ / static_cast<double>(done_steps_);
        done_steps_ = 0;
        done_seconds_ = 0.0;
        if (workers_ <= 1) return;
        if (!probing_) {
            --until_probe_;
            return;
        }
        // A probe: switch if the other size was faster (by a margin against noise), and probe
        // less often while the choice stands.
        const double here = seconds_per_step_[slot(current_)];
        const double there = seconds_per_step_[slot(team_)];
        if (!std::isnan(here) && there < 0.95 * here) {
            current_ = team_;
            interval_ = kFirstInterval;
        } else {
            interval_ = std::min(2 * interval_, kLongestInterval);
        }
        until_probe_ = interval_;
    }

  private:
    int other(int team) const { return team == 1 ? workers_ : 1; }
    static int slot(int team) { return team == 1 ? 0 : 1; }
    int workers_ = 1;
    bool adaptive_ = true;
    int current_ = 1, team_ = 1;
    double seconds_per_step_[2] = {0.0, 0.0};
    std::int64_t done_steps_ = 0;  // of the chunk in progress
    double done_seconds_ = 0.0;
    int interval_ = kFirstInterval;
    int until_probe_ = 0;
    bool probing_ = false;
};

}  // namespace tumbler
