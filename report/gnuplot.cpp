#include "report/gnuplot.hpp"

#include "core/error.hpp"

#include <fmt/core.h>

#include <cmath>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>

namespace bdisp::report {

namespace fs = std::filesystem;

namespace {

std::string quote(const std::string& s) {
    std::string out = "\"";
    for (char c : s) {
        if (c == '"' || c == '\\') out += '\\';
        out += c;
    }
    return out + "\"";
}

std::string terminal(const fs::path& out, int width, int height) {
    const std::string ext = out.extension().string();
    if (ext == ".png") return fmt::format("set terminal pngcairo size {},{} enhanced font 'Sans,10'", width, height);
    if (ext == ".svg")
        return fmt::format("set terminal svg size {},{} enhanced font 'Sans,10' background '#ffffff'", width, height);
    throw DataError(fmt::format("{}: a figure must be .png or .svg", out.string()));
}

// Writes the figure's data blocks into `data` and returns its plot commands.
std::string figure_script(const Figure& f, std::ofstream& data, const fs::path& data_path, int& block) {
    std::string s;
    s += "set title " + quote(f.title) + "\n";
    s += "set xlabel " + quote(f.x_label) + "\n";
    s += "set ylabel " + quote(f.y_label) + "\n";
    s += "set grid\nset key box opaque\n";
    s += f.equal_axes ? "set size ratio -1\n" : "set size noratio\n";
    for (const auto& c : f.extra_commands) s += c + "\n";
    std::string plot;
    for (const Series& ser : f.series) {
        if (ser.x.size() != ser.y.size())
            throw DataError(fmt::format("figure '{}': series '{}' has {} x and {} y values", f.title, ser.title,
                                        ser.x.size(), ser.y.size()));
        // A NaN x breaks the line there (one blank line: a new piece of the same data block).
        for (std::size_t i = 0; i < ser.x.size(); ++i)
            data << (std::isnan(ser.x[i]) ? std::string("\n") : fmt::format("{:.10g} {:.10g}\n", ser.x[i], ser.y[i]));
        data << "\n\n";
        if (!plot.empty()) plot += ", \\\n  ";
        plot += fmt::format("{} index {} using 1:2 with {} {} title {}", quote(data_path.string()), block, ser.style,
                            ser.extra, quote(ser.title));
        ++block;
    }
    if (plot.empty()) throw DataError(fmt::format("figure '{}' has nothing to plot", f.title));
    return s + "plot " + plot + "\n";
}

void run_gnuplot(const std::string& script, const fs::path& out, const fs::path& log_path) {
    std::error_code ec;
    fs::remove(out, ec);
    // gnuplot's own messages go to a log, so its reason can be part of ours.
    std::string quoted_log = "'";
    for (char c : log_path.string()) quoted_log += c == '\'' ? std::string("'\\''") : std::string(1, c);
    const std::string command = "gnuplot >" + quoted_log + "' 2>&1";
    FILE* pipe = ::popen(command.c_str(), "w");
    if (!pipe) throw DataError("cannot start gnuplot (install gnuplot-nox; ./run does)");
    std::fwrite(script.data(), 1, script.size(), pipe);
    const int status = ::pclose(pipe);
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    if (code == 127)
        throw DataError(fmt::format("cannot draw {}: gnuplot is not installed (install gnuplot-nox)", out.string()));
    if (code != 0) {
        std::ifstream log(log_path);
        std::string line, reason;
        while (std::getline(log, line))
            if (line.find_first_not_of(" \t^") != std::string::npos) reason = line;  // the last line says why
        throw DataError(fmt::format("gnuplot failed to draw {} (exit status {}){}", out.string(), code,
                                    reason.empty() ? std::string{} : ": " + reason));
    }
    if (!fs::exists(out, ec) || fs::file_size(out, ec) == 0)
        throw DataError(fmt::format("gnuplot wrote nothing to {}", out.string()));
}

fs::path data_file_for(const fs::path& out) {
    return fs::temp_directory_path() / fmt::format("bdisp-plot-{}-{}.dat", ::getpid(), out.filename().string());
}

}  // namespace

void draw(const Figure& figure, const fs::path& out) {
    Layout one;
    one.width_px = figure.width_px;
    one.height_px = figure.height_px;
    draw(std::vector<Figure>{figure}, one, out);
}

// A temporary file of the plot (its data, gnuplot's log), removed on every path out of draw(),
// a figure that throws while its script is written included.
class TemporaryFile {
public:
    explicit TemporaryFile(fs::path path) : m_path(std::move(path)) {}
    ~TemporaryFile() {
        std::error_code ignored;
        fs::remove(m_path, ignored);
    }
    TemporaryFile(const TemporaryFile&) = delete;
    TemporaryFile& operator=(const TemporaryFile&) = delete;
    const fs::path& path() const noexcept { return m_path; }

private:
    fs::path m_path;
};

void check_figure_path(const fs::path& out) {
    const fs::path folder = out.has_parent_path() ? out.parent_path() : fs::path(".");
    std::error_code ec;
    if (!fs::is_directory(folder, ec))
        throw DataError(fmt::format("cannot write the figure {}: the folder {} {}", out.string(), folder.string(),
                                    fs::exists(folder, ec) ? "is not a folder" : "does not exist"));
}

void draw(const std::vector<Figure>& figures, const Layout& layout, const fs::path& out) {
    check_figure_path(out);
    const TemporaryFile data_file(data_file_for(out));
    const TemporaryFile log_file(data_file.path().string() + ".log");
    const fs::path& data_path = data_file.path();
    const fs::path& log_path = log_file.path();
    std::string script = terminal(out, layout.width_px, layout.height_px) + "\n";
    script += "set output " + quote(out.string()) + "\n";
    {
        std::ofstream data(data_path);
        if (!data) throw DataError(fmt::format("cannot write the plot data file {}", data_path.string()));
        int block = 0;
        if (figures.size() > 1 || !layout.title.empty())
            script +=
                fmt::format("set multiplot layout {},{} title {}\n", layout.rows, layout.columns, quote(layout.title));
        for (const Figure& f : figures)
            // What one panel sets does not carry into the next (gnuplot's default tick format is "% h"), its
            // ranges included: window's one-launch chart sets an xrange of hours, and its map in km then showed
            // nothing of that range ("all points y value undefined").
            script += figure_script(f, data, data_path, block) +
                      "unset label\nunset arrow\nunset logscale\nset autoscale\nset format x '% h'\nset format y "
                      "'% h'\n";
        if (figures.size() > 1 || !layout.title.empty()) script += "unset multiplot\n";
        script += "set output\n";
    }
    // $BDISP_GNUPLOT_SCRIPTS: a folder that keeps each figure's script, for looking at what was drawn
    // (titles, labels) where the image is a PNG; the data file it reads is removed after drawing.
    if (const char* keep = std::getenv("BDISP_GNUPLOT_SCRIPTS"); keep && *keep) {
        const fs::path p = fs::path(keep) / (out.filename().string() + ".gp");
        std::ofstream f(p, std::ios::binary | std::ios::trunc);
        if (!f || !(f << script) || !f.flush())
            throw DataError(fmt::format("cannot keep the gnuplot script {} ($BDISP_GNUPLOT_SCRIPTS)", p.string()));
    }
    run_gnuplot(script, out, log_path);
}

}  // namespace bdisp::report
