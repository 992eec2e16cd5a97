#include "core/pipeline/plots_json.h"

#include "core/io/json_writer.h"
#include "core/pipeline/json_reader.h"

namespace vical {
namespace {

const char* StyleName(SeriesStyle s) {
  switch (s) {
    case SeriesStyle::kLine: return "line";
    case SeriesStyle::kSteps: return "steps";
    case SeriesStyle::kPoints: return "points";
    case SeriesStyle::kBand: return "band";
  }
  return "line";
}

std::vector<double> Numbers(const JsonReader& r, const nlohmann::json& v, const std::string& where) {
  const Eigen::VectorXd x = r.Vector(v, where);
  return std::vector<double>(x.data(), x.data() + x.size());
}

}  // namespace

void WritePlotsJson(const std::vector<PlotSection>& sections, const std::string& path) {
  JsonWriter w;
  w.BeginObject();
  w.Key("format").Value("vical-plots");
  w.Key("version").Value(1);
  w.Key("sections").BeginArray();
  for (const PlotSection& s : sections) {
    w.BeginObject();
    w.Key("title").Value(s.title);
    w.Key("text").Value(s.text);
    w.Key("plots").BeginArray();
    for (const Plot& p : s.plots) {
      const PlotOptions& o = p.options;
      w.BeginObject();
      w.Key("name").Value(p.name);
      w.Key("caption").Value(p.caption);
      w.Key("title").Value(o.title);
      w.Key("x_label").Value(o.x_label);
      w.Key("y_label").Value(o.y_label);
      w.Key("log_x").Value(o.log_x);
      w.Key("log_y").Value(o.log_y);
      w.Key("width").Value(o.width);
      w.Key("height").Value(o.height);
      w.Key("equal_aspect").Value(o.equal_aspect);
      w.Key("symmetric_y").Value(o.symmetric_y);
      w.Key("series").BeginArray();
      for (const PlotSeries& ps : p.series) {
        w.BeginObject();
        w.Key("label").Value(ps.label);
        w.Key("color").Value(ps.color);
        w.Key("style").Value(StyleName(ps.style));
        w.Key("dashed").Value(ps.dashed);
        w.Key("x").Value(ps.x, 7);
        w.Key("y").Value(ps.y, 6);
        if (ps.style == SeriesStyle::kBand) w.Key("y_hi").Value(ps.y_hi, 6);
        w.EndObject();
      }
      w.EndArray();
      if (p.heatmap) {
        const Heatmap& h = *p.heatmap;
        w.Key("heatmap").BeginObject();
        w.Key("cols").Value(h.cols);
        w.Key("rows").Value(h.rows);
        w.Key("x0").Value(h.x0);
        w.Key("x1").Value(h.x1);
        w.Key("y0").Value(h.y0);
        w.Key("y1").Value(h.y1);
        w.Key("value_label").Value(h.value_label);
        w.Key("colour_max").Value(h.colour_max);
        w.Key("values").Value(h.values, 6);
        w.EndObject();
      }
      w.EndObject();
    }
    w.EndArray();
    w.EndObject();
  }
  w.EndArray();
  w.EndObject();
  w.WriteFile(path);
}

std::vector<PlotSection> ReadPlotsJson(const std::string& path) {
  using json = nlohmann::json;
  const json doc = ParseJsonFile(path, "plots.json");
  const JsonReader r{path};
  if (r.String(r.Key(doc, "", "format"), "/format") != "vical-plots") r.Fail("/format", "expected \"vical-plots\"");
  if (r.Int(r.Key(doc, "", "version"), "/version") != 1) r.Fail("/version", "this vical reads version 1");
  const json& sections = r.Array(doc, "", "sections");
  std::vector<PlotSection> out;
  for (size_t i = 0; i < sections.size(); ++i) {
    const std::string at = "/sections/" + std::to_string(i);
    const json& js = sections[i];
    PlotSection s;
    s.title = r.String(r.Key(js, at, "title"), at + "/title");
    s.text = r.String(r.Key(js, at, "text"), at + "/text");
    const json& plots = r.Array(js, at, "plots");
    for (size_t k = 0; k < plots.size(); ++k) {
      const std::string pa = at + "/plots/" + std::to_string(k);
      const json& jp = plots[k];
      Plot p;
      auto str = [&](const char* key) { return r.String(r.Key(jp, pa, key), pa + "/" + key); };
      auto flag = [&](const char* key) { return r.Bool(r.Key(jp, pa, key), pa + "/" + key); };
      p.name = str("name");
      p.caption = str("caption");
      p.options.title = str("title");
      p.options.x_label = str("x_label");
      p.options.y_label = str("y_label");
      p.options.log_x = flag("log_x");
      p.options.log_y = flag("log_y");
      p.options.equal_aspect = flag("equal_aspect");
      p.options.symmetric_y = flag("symmetric_y");
      p.options.width = r.Int(r.Key(jp, pa, "width"), pa + "/width");
      p.options.height = r.Int(r.Key(jp, pa, "height"), pa + "/height");
      if (p.options.width < 100 || p.options.width > 4000 || p.options.height < 100 || p.options.height > 4000)
        r.Fail(pa + "/width", "plot size out of range (100-4000 px)");
      const json& series = r.Array(jp, pa, "series");
      for (size_t m = 0; m < series.size(); ++m) {
        const std::string sa = pa + "/series/" + std::to_string(m);
        const json& jss = series[m];
        PlotSeries ps;
        ps.label = r.String(r.Key(jss, sa, "label"), sa + "/label");
        ps.color = r.String(r.Key(jss, sa, "color"), sa + "/color");
        if (ps.color.size() != 7 || ps.color[0] != '#' ||
            ps.color.find_first_not_of("0123456789abcdefABCDEF", 1) != std::string::npos)
          r.Fail(sa + "/color", "expected a colour #rrggbb");
        const std::string style = r.String(r.Key(jss, sa, "style"), sa + "/style");
        if (style == "line") ps.style = SeriesStyle::kLine;
        else if (style == "steps") ps.style = SeriesStyle::kSteps;
        else if (style == "points") ps.style = SeriesStyle::kPoints;
        else if (style == "band") ps.style = SeriesStyle::kBand;
        else r.Fail(sa + "/style", "expected line, steps, points or band");
        ps.dashed = r.Bool(r.Key(jss, sa, "dashed"), sa + "/dashed");
        ps.x = Numbers(r, r.Key(jss, sa, "x"), sa + "/x");
        ps.y = Numbers(r, r.Key(jss, sa, "y"), sa + "/y");
        if (ps.x.size() != ps.y.size()) r.Fail(sa + "/y", "expected as many numbers as x");
        if (ps.style == SeriesStyle::kBand) {
          ps.y_hi = Numbers(r, r.Key(jss, sa, "y_hi"), sa + "/y_hi");
          if (ps.y_hi.size() != ps.x.size()) r.Fail(sa + "/y_hi", "expected as many numbers as x");
        }
        p.series.push_back(std::move(ps));
      }
      if (jp.contains("heatmap")) {
        const std::string ha = pa + "/heatmap";
        const json& jh = jp["heatmap"];
        Heatmap h;
        h.cols = r.Int(r.Key(jh, ha, "cols"), ha + "/cols");
        h.rows = r.Int(r.Key(jh, ha, "rows"), ha + "/rows");
        if (h.cols < 1 || h.rows < 1 || h.cols > 1000 || h.rows > 1000) r.Fail(ha + "/cols", "grid size out of range (1-1000)");
        h.x0 = r.FiniteNumber(r.Key(jh, ha, "x0"), ha + "/x0");
        h.x1 = r.FiniteNumber(r.Key(jh, ha, "x1"), ha + "/x1");
        h.y0 = r.FiniteNumber(r.Key(jh, ha, "y0"), ha + "/y0");
        h.y1 = r.FiniteNumber(r.Key(jh, ha, "y1"), ha + "/y1");
        if (!(h.x1 > h.x0) || !(h.y1 > h.y0)) r.Fail(ha + "/x1", "expected x1 > x0 and y1 > y0");
        h.value_label = r.String(r.Key(jh, ha, "value_label"), ha + "/value_label");
        h.colour_max = r.Number(r.Key(jh, ha, "colour_max"), ha + "/colour_max");
        h.values = Numbers(r, r.Key(jh, ha, "values"), ha + "/values");
        if (h.values.size() != static_cast<size_t>(h.cols) * h.rows) r.Fail(ha + "/values", "expected rows x cols numbers");
        p.heatmap = std::move(h);
      }
      s.plots.push_back(std::move(p));
    }
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace vical
