#include "common/tools/bench_plots.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

extern char** environ;

namespace atena::bench {

namespace {

namespace fs = std::filesystem;

constexpr const char* kPackageHint =
    "install the Debian package gnuplot-nox (deploy/install-deps.sh does), or name the program with "
    "--gnuplot";

// A gnuplot single-quoted string: '' stands for one quote inside.
std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("''") : std::string(1, c);
  return q + "'";
}

std::string Num(double v) {
  if (!std::isfinite(v)) return "NaN";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// PNG output of one chart; pngcairo draws smoother lines and text but the png (libgd) terminal
// is enough, and a gnuplot built without cairo has only that one.
std::string Terminal(int width, int height) {
  const std::string size = " size " + std::to_string(width) + "," + std::to_string(height);
  // `reset` first: no setting of the chart before leaks into this one.
  return "reset\nif (strstrt(GPVAL_TERMINALS, 'pngcairo') > 0) {\n  set terminal pngcairo noenhanced" + size +
         " font 'sans,10'\n} else {\n  set terminal png noenhanced" + size + "\n}\n";
}

const char* SweepName(const std::string& kind) {
  if (kind == "lambda") return "λ (MEO mixture weight)";
  if (kind == "delta") return "δ (uncertainty threshold)";
  if (kind == "budget") return "human budget (target share of episodes)";
  return "value";
}

struct Chart {
  std::string png, data, script;
};

Chart RunningChart(const std::vector<PlotRow>& rows, const PlotOptions& o) {
  size_t length = 0;
  for (const auto& r : rows) length = std::max(length, r.success.size());
  const int w = RunningWindow(o.window, static_cast<int>(length));
  // Trailing averages over full windows only (the first ones are too noisy to read), at most
  // ~2,000 points per line.
  const size_t step = std::max<size_t>(1, length / 2000);
  std::vector<std::vector<double>> sums(rows.size());
  for (size_t k = 0; k < rows.size(); ++k) {
    sums[k].assign(rows[k].success.size() + 1, 0.0);
    for (size_t i = 0; i < rows[k].success.size(); ++i) sums[k][i + 1] = sums[k][i] + rows[k].success[i];
  }
  std::ostringstream d;
  d << "# running SR (%) over the last " << w << " episodes; columns: episode";
  for (const auto& r : rows) d << " | " << r.label;
  d << "\n";
  for (size_t pos = static_cast<size_t>(w); pos <= length; pos += step) {
    d << pos;
    for (size_t k = 0; k < rows.size(); ++k)
      d << ' '
        << (pos < sums[k].size() ? Num(100.0 * (sums[k][pos] - sums[k][pos - w]) / w) : std::string("NaN"));
    d << "\n";
  }
  std::ostringstream s;
  s << Terminal(1100, 600) << "set output 'running_sr.png'\n"
    << "set title " << Quote("Running SR: mean success of the last " + std::to_string(w) + " episodes")
    << "\n"
    << "set xlabel 'episode (stream position)'\nset ylabel 'SR (%)'\nset yrange [0:100]\n"
    << "set key outside right top\nset grid\n";
  if (o.pass_length > 0)
    for (size_t b = o.pass_length; b < length; b += o.pass_length)
      s << "set arrow from " << b << ", graph 0 to " << b << ", graph 1 nohead dashtype 2 lc 'gray50'\n";
  s << "plot ";
  for (size_t k = 0; k < rows.size(); ++k)
    s << (k ? ", \\\n     '' " : "'running_sr.dat' ") << "using 1:" << k + 2 << " with lines lw 2 title "
      << Quote(rows[k].label);
  s << "\n";
  return {"running_sr.png", d.str(), s.str()};
}

Chart SweepChart(const std::vector<PlotRow>& rows, const std::string& kind) {
  // One block per series (gnuplot's `index`), its points in order of the swept value.
  std::vector<std::string> series;
  std::map<std::string, std::vector<const PlotRow*>> points;
  for (const auto& r : rows) {
    if (r.sweep != kind) continue;
    if (!points.count(r.series)) series.push_back(r.series);
    points[r.series].push_back(&r);
  }
  const std::string file = "sweep_" + kind + ".dat";
  std::ostringstream d;
  d << "# " << SweepName(kind) << "; columns: x sr sr_sd spl spl_sd human_pct human_pct_sd (percent);"
    << " one block per series\n";
  for (const auto& name : series) {
    auto& ps = points[name];
    std::sort(ps.begin(), ps.end(), [](const PlotRow* a, const PlotRow* b) { return a->x < b->x; });
    d << "# " << name << "\n";
    for (const PlotRow* p : ps)
      d << Num(p->x) << ' ' << Num(p->sr) << ' ' << Num(p->sr_sd) << ' ' << Num(p->spl) << ' '
        << Num(p->spl_sd) << ' ' << Num(p->human_pct) << ' ' << Num(p->human_pct_sd) << "\n";
    d << "\n\n";
  }
  const bool human = kind != "lambda";  // λ does not change who labels
  std::ostringstream s;
  s << Terminal(human ? 1500 : 1100, 500) << "set output 'sweep_" << kind << ".png'\n"
    << "set multiplot layout 1," << (human ? 3 : 2) << " title "
    << Quote(std::string(human ? "SR, SPL and the human share" : "SR and SPL") + " against " +
             SweepName(kind))
    << "\nset xlabel " << Quote(SweepName(kind))
    << "\nset grid\nset key bottom right\nset offsets graph 0.05, graph 0.05, 0, 0\n";
  auto panel = [&](const std::string& ylabel, int col) {
    s << "set ylabel " << Quote(ylabel) << "\nplot ";
    for (size_t i = 0; i < series.size(); ++i)
      s << (i ? ", \\\n     " : "") << Quote(file) << " index " << i << " using 1:" << col << ":" << col + 1
        << " with yerrorlines lw 2 title " << Quote(series[i]);
    if (col == 6 && kind == "budget")
      s << ", \\\n     100*x with lines dashtype 2 lc 'gray50' title 'target'";
    s << "\n";
  };
  panel("SR (%)", 2);
  panel("SPL (%)", 4);
  if (human) panel("human episodes (%)", 6);
  s << "unset multiplot\n";
  return {"sweep_" + kind + ".png", d.str(), s.str()};
}

Chart PassChart(const std::vector<PlotRow>& rows) {
  std::ostringstream d;
  d << "# columns: pass sr sr_sd spl spl_sd (percent); one block per row\n";
  for (const auto& r : rows) {
    d << "# " << r.label << "\n";
    for (size_t p = 0; p < r.per_pass.size(); ++p)
      d << p + 1 << ' ' << Num(r.per_pass[p][0]) << ' ' << Num(r.per_pass[p][1]) << ' '
        << Num(r.per_pass[p][2]) << ' ' << Num(r.per_pass[p][3]) << "\n";
    d << "\n\n";
  }
  std::ostringstream s;
  s << Terminal(1400, 500) << "set output 'per_pass.png'\n"
    << "set multiplot layout 1,2 title 'SR and SPL of each pass over the same split (one learner "
       "throughout)'\n"
    << "set xlabel 'pass'\nset xtics 1\nset grid\nset key bottom left\nset offsets graph 0.05, graph 0.05, "
       "0, 0\n";
  for (auto [ylabel, col] : {std::pair{"SR (%)", 2}, {"SPL (%)", 4}}) {
    s << "set ylabel " << Quote(ylabel) << "\nplot ";
    for (size_t k = 0; k < rows.size(); ++k)
      s << (k ? ", \\\n     " : "") << "'per_pass.dat' index " << k << " using 1:" << col << ":" << col + 1
        << " with yerrorlines lw 2 title " << Quote(rows[k].label);
    s << "\n";
  }
  s << "unset multiplot\n";
  return {"per_pass.png", d.str(), s.str()};
}

Chart ReliabilityChart(const std::vector<PlotRow>& rows) {
  std::ostringstream d;
  d << "# self head: columns: bin mean_predicted observed count share (0..1); empty bins left out;"
    << " one block per row\n";
  std::vector<std::string> labels;
  for (const auto& r : rows) {
    if (r.reliability.empty()) continue;
    double n = 0;
    for (const auto& b : r.reliability) n += b[2];
    d << "# " << r.label << "\n";
    for (size_t b = 0; b < r.reliability.size(); ++b)
      if (r.reliability[b][2] > 0)
        d << b + 1 << ' ' << Num(r.reliability[b][0]) << ' ' << Num(r.reliability[b][1]) << ' '
          << Num(r.reliability[b][2]) << ' ' << Num(n > 0 ? r.reliability[b][2] / n : 0) << "\n";
    d << "\n\n";
    labels.push_back(r.label);
  }
  // Colours by row index, so that a row has the same one in both panels.
  std::ostringstream s;
  s << Terminal(1400, 560) << "set output 'reliability.png'\n"
    << "set multiplot layout 1,2 title 'Self-prediction head on the stream: predicted success against "
       "the outcome'\n"
    << "set grid\nset key top left\nset xrange [0:1]\n"
    << "set xlabel 'predicted success σ(head) (bin mean)'\nset ylabel 'observed SR of the bin'\n"
    << "set yrange [0:1]\nset size ratio -1\nplot x with lines dashtype 2 lc 'gray50' title 'calibrated'";
  for (size_t i = 0; i < labels.size(); ++i)
    s << ", \\\n     'reliability.dat' index " << i << " using 2:3 with linespoints lw 2 pt 7 lc " << i + 1
      << " title " << Quote(labels[i]);
  s << "\nset size noratio\nset autoscale y\nset yrange [0:*]\nset xlabel 'predicted success "
       "σ(head) (bin mean)'\nset ylabel 'share of the episodes'\nset key top right\nplot ";
  for (size_t i = 0; i < labels.size(); ++i)
    s << (i ? ", \\\n     " : "") << "'reliability.dat' index " << i
      << " using 2:5 with linespoints lw 2 pt 7 lc " << i + 1 << " title " << Quote(labels[i]);
  s << "\nunset multiplot\n";
  return {"reliability.png", d.str(), s.str()};
}

Chart RankChart(const std::vector<PlotRow>& rows) {
  std::ostringstream d;
  d << "# columns: bin_start sr spl episodes (percent; episodes of the building run before, in bins of 10);"
    << " one block per row\n";
  for (const auto& r : rows) {
    d << "# " << r.label << "\n";
    for (const auto& b : r.by_rank)
      d << Num(b[0]) << ' ' << Num(b[1]) << ' ' << Num(b[2]) << ' ' << Num(b[3]) << "\n";
    d << "\n\n";
  }
  std::ostringstream s;
  s << Terminal(1400, 500) << "set output 'by_building_rank.png'\n"
    << "set multiplot layout 1,2 title 'SR and SPL against the episodes already run in the building "
       "(persistent environment; seeds pooled)'\n"
    << "set xlabel 'episodes of the building run before (bin start)'\nset grid\nset key bottom right\n";
  for (auto [ylabel, col] : {std::pair{"SR (%)", 2}, {"SPL (%)", 3}}) {
    s << "set ylabel " << Quote(ylabel) << "\nplot ";
    for (size_t k = 0; k < rows.size(); ++k)
      s << (k ? ", \\\n     " : "") << "'by_building_rank.dat' index " << k << " using 1:" << col
        << " with linespoints lw 2 title " << Quote(rows[k].label);
    s << "\n";
  }
  s << "unset multiplot\n";
  return {"by_building_rank.png", d.str(), s.str()};
}

Status WriteText(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::trunc);
  out << text;
  out.close();
  if (!out) return Status::IoError(p.string() + ": cannot write");
  return Status::Ok();
}

std::string Tail(const fs::path& p, size_t max_chars) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string s = ss.str();
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s.size() > max_chars ? "..." + s.substr(s.size() - max_chars) : s;
}

// Runs `gnuplot plots.gp` in `dir`, its output into gnuplot.log there.
Status RunGnuplot(const std::string& program, const fs::path& dir) {
  const std::string log = (dir / "gnuplot.log").string();
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addchdir_np(&fa, dir.c_str());
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  std::string prog = program, script = "plots.gp";
  char* argv[] = {prog.data(), script.data(), nullptr};
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, prog.c_str(), &fa, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0)
    return Status::Unavailable("cannot run " + program + ": " + std::strerror(rc) + "; " + kPackageHint);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return Status::Internal(std::string("waiting for gnuplot: ") + std::strerror(errno));
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    return Status::Unavailable(program + " failed (" +
                               (WIFEXITED(status) ? "exit code " + std::to_string(WEXITSTATUS(status))
                                                  : std::string("killed by a signal")) +
                               ") on " + (dir / "plots.gp").string() + ": " + Tail(log, 600));
  return Status::Ok();
}

}  // namespace

Result<std::string> FindGnuplot(const std::string& program) {
  auto executable = [](const std::string& p) {
    struct stat st;
    return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::access(p.c_str(), X_OK) == 0;
  };
  if (program.find('/') != std::string::npos) {
    if (executable(program)) return fs::absolute(program).string();
    return Status::NotFound("gnuplot: no executable " + program + " (--plots needs gnuplot; " + kPackageHint +
                            ")");
  }
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "");
  for (std::string d; std::getline(dirs, d, ':');) {
    const std::string p = (d.empty() ? std::string(".") : d) + "/" + program;
    if (executable(p)) return fs::absolute(p).string();
  }
  return Status::NotFound("gnuplot: " + program + " is not on PATH (--plots needs gnuplot; " + kPackageHint +
                          ")");
}

int RunningWindow(int requested, int length) {
  if (length <= 0) return 1;
  if (requested > 0) return std::min(requested, length);
  return std::clamp(length / 10, 1, 200);
}

Result<std::vector<std::string>> WritePlots(const std::vector<PlotRow>& rows, const PlotOptions& options) {
  if (rows.empty()) return Status::InvalidArgument("plots: no rows to draw");
  auto gnuplot = FindGnuplot(options.gnuplot);
  if (!gnuplot.ok()) return gnuplot.status();
  const fs::path dir = fs::absolute(options.dir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return Status::IoError(dir.string() + ": cannot create the plots directory: " + ec.message());

  std::vector<Chart> charts{RunningChart(rows, options)};
  for (const char* kind : {"lambda", "delta", "budget"})
    if (std::any_of(rows.begin(), rows.end(), [&](const PlotRow& r) { return r.sweep == kind; }))
      charts.push_back(SweepChart(rows, kind));
  if (std::any_of(rows.begin(), rows.end(), [](const PlotRow& r) { return r.per_pass.size() > 1; }))
    charts.push_back(PassChart(rows));
  if (std::any_of(rows.begin(), rows.end(), [](const PlotRow& r) { return !r.reliability.empty(); }))
    charts.push_back(ReliabilityChart(rows));
  if (std::all_of(rows.begin(), rows.end(), [](const PlotRow& r) { return !r.by_rank.empty(); }))
    charts.push_back(RankChart(rows));

  // Charts of an earlier run into the same directory must not pass for this run's.
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    const bool ours = name.rfind("running_sr.", 0) == 0 || name.rfind("sweep_", 0) == 0 ||
                      name.rfind("per_pass.", 0) == 0 || name.rfind("reliability.", 0) == 0 ||
                      name.rfind("by_building_rank.", 0) == 0;
    if (ours && (e.path().extension() == ".png" || e.path().extension() == ".dat")) fs::remove(e.path(), ec);
  }
  std::string script =
      "# Written by atena-bench --plots; re-plot with: cd " + dir.string() + " && gnuplot plots.gp\n";
  std::vector<std::string> pngs;
  for (const auto& c : charts) {
    const fs::path png = dir / c.png;
    ATENA_RETURN_IF_ERROR(WriteText(dir / (png.stem().string() + ".dat"), c.data));
    script += "\n" + c.script + "set output\n";
    pngs.push_back(png.string());
  }
  ATENA_RETURN_IF_ERROR(WriteText(dir / "plots.gp", script));
  ATENA_RETURN_IF_ERROR(RunGnuplot(*gnuplot, dir));
  for (const auto& p : pngs)
    if (!fs::exists(p) || fs::file_size(p, ec) == 0)
      return Status::IoError("gnuplot wrote no " + p + " (see " + (dir / "gnuplot.log").string() + ")");
  return pngs;
}

}  // namespace atena::bench
