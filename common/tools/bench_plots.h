// atena-bench --plots: PNG charts drawn by gnuplot, run as a subprocess on a generated script.
// The data files and the script (plots.gp) stay beside the PNGs, so that a user can change the
// script and re-plot with `cd DIR && gnuplot plots.gp`.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "common/core/status.h"

namespace atena::bench {

// One row of atena-bench's table, summarised over its seeds.
struct PlotRow {
  std::string label;   // the table row: a legend entry
  std::string series;  // the line a sweep point belongs to (method, plus the ablation if any)
  std::string sweep;   // the swept setting ("lambda", "delta", "budget"), or "" for none
  double x = 0;        // its value on this row
  // Means and standard deviations over seeds, in percent.
  double sr = 0, sr_sd = 0, spl = 0, spl_sd = 0, human_pct = 0, human_pct_sd = 0;
  std::vector<double> success;                  // per stream position: mean SR over seeds, 0..1
  std::vector<std::array<double, 4>> per_pass;  // each pass: sr, sr_sd, spl, spl_sd
  // The self head's reliability diagram over the seeds' episodes, per bin of σ(head): mean
  // prediction, observed success rate (both 0..1) and episode count; empty without a head.
  std::vector<std::array<double, 3>> reliability;
  // SR and SPL (percent) against the episodes of the building run before, in bins: bin start,
  // SR, SPL, episodes (seeds pooled).
  std::vector<std::array<double, 4>> by_rank;
};

struct PlotOptions {
  std::string dir;                  // created when missing
  std::string gnuplot = "gnuplot";  // resolved by FindGnuplot
  int window = 0;                   // running-SR moving average; 0: 10 % of the stream, at most 200
  int pass_length = 0;              // episodes per pass: dashed lines between passes (0: none)
};

// `program` itself when it contains a '/', else the first executable of that name on PATH.
// Errors (NotFound): none there; the message names the Debian package that provides gnuplot.
Result<std::string> FindGnuplot(const std::string& program);

// The moving-average window the running-SR chart uses for a stream of `length` episodes.
int RunningWindow(int requested, int length);

// Writes into options.dir: running_sr.png (every row's running SR over the stream position),
// sweep_<kind>.png for each sweep kind the rows hold (SR, SPL and, for δ and the budget, the
// human share against the swept value, one line per series), per_pass.png when a row has more
// than one pass, reliability.png when a row has self-head predictions, by_building_rank.png (SR and
// SPL against the episodes already run in the building); each with its .dat file,
// and plots.gp. Returns the PNG paths. Errors: I/O,
// gnuplot failing (its output is in DIR/gnuplot.log and quoted in the message), a PNG missing
// or empty afterwards.
Result<std::vector<std::string>> WritePlots(const std::vector<PlotRow>& rows, const PlotOptions& options);

}  // namespace atena::bench
