#pragma once
// Figures drawn by gnuplot (Debian's gnuplot-nox, pngcairo and svg terminals), driven as a
// subprocess: the data go to a temporary file, the script to gnuplot's stdin.

#include <filesystem>
#include <string>
#include <vector>

namespace bdisp::report {

struct Series {
    std::string title;
    std::vector<double> x, y;  ///< a NaN x breaks a line into pieces (coastlines)
    /// gnuplot style: "lines", "points", "linespoints"; plus extra gnuplot words ("lw 2", "pt 7 ps 0.5", "dt 2").
    std::string style = "lines";
    std::string extra;
};

struct Figure {
    std::string title;
    std::string x_label;  ///< with the unit, e.g. "altitude difference (km)"
    std::string y_label;
    std::vector<Series> series;
    bool equal_axes = false;  ///< same scale on x and y (maps)
    int width_px = 900, height_px = 650;
    /// More gnuplot commands, e.g. "set key top left".
    std::vector<std::string> extra_commands;
};

/// Several figures side by side or stacked, in one image.
struct Layout {
    int rows = 1, columns = 1;
    std::string title;
    int width_px = 900, height_px = 650;
};

/// Draws one figure to `out` (.png or .svg, by extension). Throws DataError naming the file when
/// gnuplot is missing, fails, or writes nothing. With $BDISP_GNUPLOT_SCRIPTS set to a folder, the
/// script of every figure is also written there as NAME.gp (NAME: the figure's file name).
/// Throws DataError when the folder of the figure `out` does not exist or is not a folder (draw
/// checks it too; a command calls it first so that nothing is computed for a figure that cannot be
/// written).
void check_figure_path(const std::filesystem::path& out);

void draw(const Figure& figure, const std::filesystem::path& out);

/// Draws several figures in a grid (multiplot) to one image.
void draw(const std::vector<Figure>& figures, const Layout& layout, const std::filesystem::path& out);

}  // namespace bdisp::report
