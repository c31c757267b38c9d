// The self-contained HTML report of the main job and the studies (report.h).
#include "r2s2/core/report.h"

#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"

namespace r2s2 {

std::string html_escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

HtmlReport::HtmlReport(std::string title) : title_(std::move(title)) {}

void HtmlReport::heading(const std::string& text, int level) {
  if (level < 1 || level > 6) throw Error("report: heading level must be 1..6");
  const std::string tag = "h" + std::to_string(level);
  body_ += "<" + tag + ">" + html_escape(text) + "</" + tag + ">\n";
}

void HtmlReport::paragraph(const std::string& text) { body_ += "<p>" + html_escape(text) + "</p>\n"; }


void HtmlReport::table(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows,
                       const std::string& caption) {
  body_ += "<table>\n";
  if (!caption.empty()) body_ += "<caption>" + html_escape(caption) + "</caption>\n";
  body_ += "<tr>";
  for (const auto& h : header) body_ += "<th>" + html_escape(h) + "</th>";
  body_ += "</tr>\n";
  for (const auto& row : rows) {
    if (row.size() != header.size())
      throw Error("report: table row has " + std::to_string(row.size()) + " cells, header has " +
                  std::to_string(header.size()));
    body_ += "<tr>";
    for (const auto& cell : row) body_ += "<td>" + html_escape(cell) + "</td>";
    body_ += "</tr>\n";
  }
  body_ += "</table>\n";
}

void HtmlReport::images(const std::vector<std::string>& paths, const std::vector<std::string>& captions) {
  if (paths.size() != captions.size()) throw Error("report: each image needs a caption");
  body_ += "<div class=\"row\">\n";
  for (std::size_t i = 0; i < paths.size(); ++i) {
    body_ += "<figure><img src=\"" + html_escape(paths[i]) + "\" alt=\"" + html_escape(captions[i]) +
             "\"><figcaption>" + html_escape(captions[i]) + "</figcaption></figure>\n";
    image_paths_.push_back(paths[i]);
  }
  body_ += "</div>\n";
}

std::string HtmlReport::html() const {
  return "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" + html_escape(title_) +
         "</title>\n<style>\nbody{font-family:sans-serif;max-width:1400px;margin:2em auto;padding:0 1em;color:#222}\n"
         "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:4px 10px;text-align:right}\n"
         "th{background:#eee}caption{font-weight:bold;margin-bottom:4px}\n.row{display:flex;flex-wrap:wrap;gap:16px}\n"
         "figure{margin:0}img{max-width:640px;border:1px solid #ddd}figcaption{font-size:90%;color:#555}\n"
         "pre{background:#f6f6f6;padding:8px;overflow-x:auto}\n</style>\n</head>\n<body>\n<h1>" +
         html_escape(title_) + "</h1>\n" + body_ +
         // Marks the page once every image has decoded (or failed), so headless checks and readers see it.
         "<p id=\"image-check\" data-state=\"pending\"></p>\n<script>\nwindow.addEventListener('load',function(){"
         "var imgs=document.images,bad=[];for(var i=0;i<imgs.length;i++){if(!imgs[i].complete||imgs[i].naturalWidth===0)"
         "bad.push(imgs[i].getAttribute('src'));}var e=document.getElementById('image-check');"
         "e.setAttribute('data-state',bad.length?'broken':'ok');e.setAttribute('data-images',imgs.length);"
         "e.textContent=bad.length?('Missing images: '+bad.join(', ')):(imgs.length+' images loaded');});\n</script>\n"
         "</body>\n</html>\n";
}

void HtmlReport::write(const std::string& path) const { write_text_atomic(path, html()); }

}  // namespace r2s2
