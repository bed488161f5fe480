#include "io/mesh_io.h"

#include <algorithm>
#include <bit>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <string_view>
#include <vector>

#include "io/input_limits.h"

namespace penumbra {
namespace {

std::string read_file_bytes(const std::string& path) {
    std::string bytes, error;
    if (!read_file_limited(path, kMaxMeshFileBytes, bytes, error)) {
        throw MeshError(path + ": " + error);
    }
    return bytes;
}

std::string lower_extension(const std::string& path) {
    auto dot = path.find_last_of('.');
    auto slash = path.find_last_of("/\\");
    if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
    std::string ext = path.substr(dot);
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return ext;
}

// ---------------------------------------------------------------------------------------------
// PLY

enum class PlyType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

std::optional<PlyType> ply_type(std::string_view name) {
    struct Entry {
        std::string_view name;
        PlyType type;
    };
    // Both the original names and the sized aliases occur in the wild.
    static constexpr Entry kTypes[] = {
        {"char", PlyType::Int8},      {"int8", PlyType::Int8},       {"uchar", PlyType::UInt8},
        {"uint8", PlyType::UInt8},    {"short", PlyType::Int16},     {"int16", PlyType::Int16},
        {"ushort", PlyType::UInt16},  {"uint16", PlyType::UInt16},   {"int", PlyType::Int32},
        {"int32", PlyType::Int32},    {"uint", PlyType::UInt32},     {"uint32", PlyType::UInt32},
        {"float", PlyType::Float32},  {"float32", PlyType::Float32}, {"double", PlyType::Float64},
        {"float64", PlyType::Float64}};
    for (const Entry& e : kTypes) {
        if (e.name == name) return e.type;
    }
    return std::nullopt;
}

int ply_type_size(PlyType t) {
    switch (t) {
        case PlyType::Int8:
        case PlyType::UInt8:
            return 1;
        case PlyType::Int16:
        case PlyType::UInt16:
            return 2;
        case PlyType::Int32:
        case PlyType::UInt32:
        case PlyType::Float32:
            return 4;
        case PlyType::Float64:
            return 8;
    }
    return 0;
}

bool ply_is_integer(PlyType t) { return t != PlyType::Float32 && t != PlyType::Float64; }

// The values a type holds; an ascii value outside them is an error (a list length or an index
// of 1e300 must not reach an integer conversion). Floats take any finite double.
std::pair<double, double> ply_range(PlyType t) {
    switch (t) {
        case PlyType::Int8:
            return {-128, 127};
        case PlyType::UInt8:
            return {0, 255};
        case PlyType::Int16:
            return {-32768, 32767};
        case PlyType::UInt16:
            return {0, 65535};
        case PlyType::Int32:
            return {-2147483648.0, 2147483647.0};
        case PlyType::UInt32:
            return {0, 4294967295.0};
        case PlyType::Float32:
        case PlyType::Float64:
            break;
    }
    return {-std::numeric_limits<double>::max(), std::numeric_limits<double>::max()};
}

struct PlyProperty {
    std::string name;
    PlyType type = PlyType::Float32;  // item type for lists
    bool is_list = false;
    PlyType count_type = PlyType::UInt8;
};

struct PlyElement {
    std::string name;
    uint64_t count = 0;
    std::vector<PlyProperty> properties;
};

// The fewest bytes one instance of an element can take: ascii values need a digit and a
// separator, binary ones their size (a list at least its count). The header's counts are checked
// against the data with it, so a lying count fails at once instead of looping.
uint64_t ply_min_element_bytes(const std::vector<PlyProperty>& properties, bool ascii) {
    uint64_t bytes = 0;
    for (const PlyProperty& p : properties) {
        bytes +=
            ascii ? 2 : static_cast<uint64_t>(ply_type_size(p.is_list ? p.count_type : p.type));
    }
    return bytes;
}

enum class PlyFormat { Ascii, BinaryLittleEndian, BinaryBigEndian };

// Which value is being read, formatted only when there is an error: building the text for
// every value would dominate the time to read a large mesh.
struct PlyValueName {
    const std::string& element;
    uint64_t index;
    const std::string& property;
    int64_t item = -1;  // list item, or -1 for a scalar
    bool list_length = false;

    std::string str() const {
        // Appended piecewise: GCC 12 -O3 warns (-Wrestrict, a false positive) on
        // "literal" + std::string here.
        std::string s = list_length ? "the list length of " : "";
        s.append(element).append(" ").append(std::to_string(index)).append(" ").append(property);
        if (item >= 0) s.append("[").append(std::to_string(item)).append("]");
        return s;
    }
};

std::vector<std::string_view> split_words(std::string_view line) {
    std::vector<std::string_view> words;
    size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
        size_t start = i;
        while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
        if (i > start) words.push_back(line.substr(start, i - start));
    }
    return words;
}

// Whitespace-separated values after the header, remembering the line of each for messages.
class PlyAsciiSource {
  public:
    PlyAsciiSource(const std::string& bytes, size_t pos, int line, const std::string& name)
        : bytes_(bytes), pos_(pos), line_(line), name_(name) {}

    double read(PlyType type, const PlyValueName& what) {
        while (pos_ < bytes_.size() && std::isspace(static_cast<unsigned char>(bytes_[pos_]))) {
            if (bytes_[pos_] == '\n') ++line_;
            ++pos_;
        }
        if (pos_ >= bytes_.size()) fail("unexpected end of file; expected " + what.str());
        size_t start = pos_;
        while (pos_ < bytes_.size() && !std::isspace(static_cast<unsigned char>(bytes_[pos_]))) {
            ++pos_;
        }
        std::string token = bytes_.substr(start, pos_ - start);
        char* end = nullptr;
        errno = 0;
        double value = std::strtod(token.c_str(), &end);
        if (end != token.c_str() + token.size() || !std::isfinite(value) || errno == ERANGE) {
            fail("expected a finite number for " + what.str() + ", found '" + token + "'");
        }
        if (ply_is_integer(type) && value != std::floor(value)) {
            fail("expected an integer for " + what.str() + ", found '" + token + "'");
        }
        auto [lo, hi] = ply_range(type);
        if (value < lo || value > hi) {
            fail("value '" + token + "' for " + what.str() + " is outside the range of its type [" +
                 std::to_string(static_cast<long long>(lo)) + ", " +
                 std::to_string(static_cast<long long>(hi)) + "]");
        }
        return value;
    }

    [[noreturn]] void fail(const std::string& message) const {
        throw MeshError(name_ + ":" + std::to_string(line_) + ": " + message);
    }

  private:
    const std::string& bytes_;
    size_t pos_;
    int line_;
    const std::string& name_;
};

class PlyBinarySource {
  public:
    PlyBinarySource(const std::string& bytes, size_t pos, bool big_endian, const std::string& name)
        : bytes_(bytes),
          pos_(pos),
          swap_(big_endian != (std::endian::native == std::endian::big)),
          name_(name) {}

    double read(PlyType type, const PlyValueName& what) {
        int size = ply_type_size(type);
        if (bytes_.size() - pos_ < static_cast<size_t>(size)) {
            fail("unexpected end of file; expected " + what.str());
        }
        unsigned char raw[8];
        std::memcpy(raw, bytes_.data() + pos_, size);
        if (swap_) std::reverse(raw, raw + size);
        pos_ += size;
        double value = 0;
        switch (type) {
            case PlyType::Int8:
                value = load<int8_t>(raw);
                break;
            case PlyType::UInt8:
                value = load<uint8_t>(raw);
                break;
            case PlyType::Int16:
                value = load<int16_t>(raw);
                break;
            case PlyType::UInt16:
                value = load<uint16_t>(raw);
                break;
            case PlyType::Int32:
                value = load<int32_t>(raw);
                break;
            case PlyType::UInt32:
                value = load<uint32_t>(raw);
                break;
            case PlyType::Float32:
                value = load<float>(raw);
                break;
            case PlyType::Float64:
                value = load<double>(raw);
                break;
        }
        if (!std::isfinite(value)) fail("non-finite value for " + what.str());
        return value;
    }

    [[noreturn]] void fail(const std::string& message) const {
        throw MeshError(name_ + ": binary data at byte " + std::to_string(pos_) + ": " + message);
    }

  private:
    template <typename T>
    static double load(const unsigned char* raw) {
        T v;
        std::memcpy(&v, raw, sizeof(T));
        return static_cast<double>(v);
    }

    const std::string& bytes_;
    size_t pos_;
    bool swap_;
    const std::string& name_;
};

struct PlyHeader {
    PlyFormat format = PlyFormat::Ascii;
    std::vector<PlyElement> elements;
    size_t data_offset = 0;
    int data_line = 1;  // line number of the first data line (ascii)
};

// With `ran_out`, bytes that end before 'end_header' (the start of a file) set it and give an
// empty header instead of an error.
PlyHeader parse_ply_header(const std::string& bytes, const std::string& name,
                           bool* ran_out = nullptr) {
    PlyHeader header;
    size_t pos = 0;
    int line_number = 0;
    bool have_format = false;
    auto fail = [&](const std::string& message) -> void {
        throw MeshError(name + ":" + std::to_string(line_number) + ": " + message);
    };
    while (true) {
        if (pos >= bytes.size()) {
            if (ran_out) {
                *ran_out = true;
                return {};
            }
            ++line_number;
            fail("unexpected end of file in the header; expected 'end_header'");
        }
        size_t eol = bytes.find('\n', pos);
        if (eol == std::string::npos) eol = bytes.size();
        std::string_view line(bytes.data() + pos, eol - pos);
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        pos = std::min(eol + 1, bytes.size());
        ++line_number;
        auto words = split_words(line);

        if (line_number == 1) {
            if (words.size() != 1 || words[0] != "ply")
                fail("not a PLY file (first line is not 'ply')");
            continue;
        }
        if (words.empty()) continue;
        std::string_view keyword = words[0];
        if (keyword == "comment" || keyword == "obj_info") continue;
        if (keyword == "format") {
            if (words.size() != 3)
                fail("expected 'format <ascii|binary_little_endian|binary_big_endian> 1.0'");
            if (words[1] == "ascii") {
                header.format = PlyFormat::Ascii;
            } else if (words[1] == "binary_little_endian") {
                header.format = PlyFormat::BinaryLittleEndian;
            } else if (words[1] == "binary_big_endian") {
                header.format = PlyFormat::BinaryBigEndian;
            } else {
                fail("unknown format '" + std::string(words[1]) +
                     "'; expected ascii, binary_little_endian or binary_big_endian");
            }
            have_format = true;
        } else if (keyword == "element") {
            if (words.size() != 3) fail("expected 'element <name> <count>'");
            std::string count_text(words[2]);
            char* end = nullptr;
            errno = 0;
            unsigned long long count = std::strtoull(count_text.c_str(), &end, 10);
            bool digits =
                !count_text.empty() && std::all_of(count_text.begin(), count_text.end(),
                                                   [](char c) { return c >= '0' && c <= '9'; });
            if (!digits || end != count_text.data() + count_text.size() || errno == ERANGE) {
                fail("expected a non-negative element count, found '" + count_text + "'");
            }
            header.elements.push_back({std::string(words[1]), count, {}});
        } else if (keyword == "property") {
            if (header.elements.empty()) fail("'property' before any 'element'");
            PlyProperty prop;
            std::optional<PlyType> type;
            if (words.size() >= 2 && words[1] == "list") {
                if (words.size() != 5)
                    fail("expected 'property list <count type> <item type> <name>'");
                auto count_type = ply_type(words[2]);
                type = ply_type(words[3]);
                if (!count_type) fail("unknown property type '" + std::string(words[2]) + "'");
                if (!ply_is_integer(*count_type)) fail("list count type must be an integer type");
                prop.is_list = true;
                prop.count_type = *count_type;
                if (!type) fail("unknown property type '" + std::string(words[3]) + "'");
                prop.name = words[4];
            } else {
                if (words.size() != 3) fail("expected 'property <type> <name>'");
                type = ply_type(words[1]);
                if (!type) fail("unknown property type '" + std::string(words[1]) + "'");
                prop.name = words[2];
            }
            prop.type = *type;
            header.elements.back().properties.push_back(prop);
        } else if (keyword == "end_header") {
            if (!have_format) fail("missing 'format' line before 'end_header'");
            header.data_offset = pos;
            header.data_line = line_number + 1;
            return header;
        } else {
            fail("unknown header line '" + std::string(keyword) + "'");
        }
    }
}

// Where the vertex positions and face indices are in a header's elements, after checking that
// the header's counts fit in the bytes after it.
struct PlyLayout {
    const PlyElement* vertex = nullptr;
    const PlyElement* face = nullptr;
    int xyz[3] = {-1, -1, -1};
    int index_property = -1;
};

PlyLayout ply_layout(const PlyHeader& header, uint64_t bytes_after_header,
                     const std::string& name) {
    PlyLayout layout;
    for (const PlyElement& element : header.elements) {
        if (element.name == "vertex") {
            layout.vertex = &element;
            for (size_t p = 0; p < element.properties.size(); ++p) {
                const PlyProperty& prop = element.properties[p];
                for (int axis = 0; axis < 3; ++axis) {
                    if (!prop.is_list && prop.name == std::string(1, char('x' + axis))) {
                        layout.xyz[axis] = static_cast<int>(p);
                    }
                }
            }
        } else if (element.name == "face") {
            layout.face = &element;
            for (size_t p = 0; p < element.properties.size(); ++p) {
                const PlyProperty& prop = element.properties[p];
                if (prop.is_list &&
                    (prop.name == "vertex_indices" || prop.name == "vertex_index")) {
                    layout.index_property = static_cast<int>(p);
                }
            }
        }
    }
    if (!layout.vertex) throw MeshError(name + ": no 'vertex' element in the header");
    for (int axis = 0; axis < 3; ++axis) {
        if (layout.xyz[axis] < 0) {
            throw MeshError(name + ": the 'vertex' element has no scalar property '" +
                            std::string(1, char('x' + axis)) + "'");
        }
    }
    if (!layout.face) throw MeshError(name + ": no 'face' element in the header");
    if (layout.index_property < 0) {
        throw MeshError(name + ": the 'face' element has no list property 'vertex_indices'");
    }
    if (layout.vertex->count > static_cast<uint64_t>(std::numeric_limits<int>::max())) {
        throw MeshError(name + ": too many vertices (" + std::to_string(layout.vertex->count) +
                        ")");
    }

    // Every element with properties takes some bytes per instance: the counts in the header
    // must fit in what follows it (ascii: the last value needs no separator, hence the +1).
    bool ascii = header.format == PlyFormat::Ascii;
    uint64_t data_bytes = bytes_after_header + (ascii ? 1 : 0);
    for (const PlyElement& element : header.elements) {
        uint64_t each = ply_min_element_bytes(element.properties, ascii);
        if (each > 0 && element.count > data_bytes / each) {
            throw MeshError(name + ": the header declares " + std::to_string(element.count) + " '" +
                            element.name + "' elements of at least " + std::to_string(each) +
                            " bytes each, but only " + std::to_string(bytes_after_header) +
                            " bytes follow the header");
        }
        if (each > 0) data_bytes -= element.count * each;
    }

    return layout;
}

// Walks every element in file order (data for unknown elements and properties must still be
// consumed to reach what follows), keeping vertex positions and face index lists.
template <typename Source>
MeshShape read_ply_body(const PlyHeader& header, Source& source, uint64_t bytes_after_header,
                        const std::string& name) {
    const PlyLayout layout = ply_layout(header, bytes_after_header, name);
    const PlyElement* vertex = layout.vertex;
    const PlyElement* face = layout.face;
    const int* xyz = layout.xyz;
    const int index_property = layout.index_property;
    MeshShape mesh;
    mesh.source = name;
    std::vector<int> polygon;
    for (const PlyElement& element : header.elements) {
        if (element.properties.empty()) continue;  // no data to read, whatever its count
        bool is_vertex = &element == vertex;
        bool is_face = &element == face;
        for (uint64_t i = 0; i < element.count; ++i) {
            Vec3 position;
            polygon.clear();
            for (size_t p = 0; p < element.properties.size(); ++p) {
                const PlyProperty& prop = element.properties[p];
                PlyValueName what{element.name, i, prop.name};
                if (!prop.is_list) {
                    double v = source.read(prop.type, what);
                    if (is_vertex) {
                        for (int axis = 0; axis < 3; ++axis) {
                            if (static_cast<int>(p) == xyz[axis]) position[axis] = v;
                        }
                    }
                    continue;
                }
                PlyValueName length_name{element.name, i, prop.name, -1, true};
                double count = source.read(prop.count_type, length_name);
                if (count < 0) source.fail("negative list length for " + length_name.str());
                bool keep = is_face && static_cast<int>(p) == index_property;
                if (keep && count < 3) {
                    source.fail("face " + std::to_string(i) + " has " +
                                std::to_string(static_cast<int>(count)) +
                                " vertices; a face needs at least 3");
                }
                for (uint64_t k = 0; k < static_cast<uint64_t>(count); ++k) {
                    double v = source.read(prop.type,
                                           {element.name, i, prop.name, static_cast<int64_t>(k)});
                    if (!keep) continue;
                    // Checked against the header's count, so faces may precede vertices.
                    if (v < 0 || v >= static_cast<double>(vertex->count) || v != std::floor(v)) {
                        // %g, not an integer conversion: a float index can be 1e300.
                        char shown[32];
                        std::snprintf(shown, sizeof shown, "%.17g", v);
                        source.fail("face " + std::to_string(i) + " refers to vertex " + shown +
                                    "; the file has " + std::to_string(vertex->count) +
                                    " vertices");
                    }
                    polygon.push_back(static_cast<int>(v));
                }
            }
            if (is_vertex) mesh.vertices.push_back(position);
            // A fan is exact for the convex polygons PLY exporters write.
            for (size_t k = 2; k < polygon.size(); ++k) {
                mesh.triangles.push_back({polygon[0], polygon[k - 1], polygon[k]});
            }
        }
    }
    if (mesh.triangles.empty()) throw MeshError(name + ": the file contains no faces");
    return mesh;
}

// ---------------------------------------------------------------------------------------------
// OBJ: our own strict reader of the statements a triangle mesh needs. Numbers are parsed with
// std::from_chars, so an overflowing exponent, NaN or inf is an error with its line instead of
// undefined behaviour or a silent 0 (what a general-purpose reader gave us).

// Statements that carry nothing a penumbra mesh uses: texture and normal data, grouping,
// materials, smoothing, and the free-form geometry statements (which a polygon mesh lacks).
constexpr std::string_view kObjIgnored[] = {
    "vt",         "vn",        "vp",    "vw",       "o",        "g",    "s",      "mg",
    "usemtl",     "mtllib",    "l",     "p",        "cstype",   "deg",  "bmat",   "step",
    "curv",       "curv2",     "surf",  "parm",     "trim",     "hole", "scrv",   "sp",
    "end",        "con",       "bevel", "c_interp", "d_interp", "lod",  "usemap", "maplib",
    "shadow_obj", "trace_obj", "ctech", "stech",    "call",     "csh"};

class ObjLines {
  public:
    ObjLines(const std::string& bytes, const std::string& name) : bytes_(bytes), name_(name) {}

    // The next line without its end-of-line and comment; false at the end of the file.
    bool next(std::string_view& line) {
        if (pos_ >= bytes_.size()) return false;
        size_t eol = bytes_.find('\n', pos_);
        if (eol == std::string::npos) eol = bytes_.size();
        line = std::string_view(bytes_.data() + pos_, eol - pos_);
        pos_ = eol + 1;
        ++line_;
        if (auto hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
        return true;
    }

    [[noreturn]] void fail(const std::string& message) const {
        throw MeshError(name_ + ":" + std::to_string(line_) + ": " + message);
    }

  private:
    const std::string& bytes_;
    const std::string& name_;
    size_t pos_ = 0;
    size_t line_ = 0;
};

double obj_number(std::string_view word, const ObjLines& lines) {
    double value = 0;
    const char* first = word.data();
    const char* last = word.data() + word.size();
    if (first != last && *first == '+') ++first;  // from_chars does not take a leading '+'
    auto [end, ec] = std::from_chars(first, last, value);
    if (ec == std::errc::result_out_of_range) {
        lines.fail("number '" + std::string(word) + "' is out of range");
    }
    if (ec != std::errc() || end != last) {
        lines.fail("expected a number, found '" + std::string(word) + "'");
    }
    if (!std::isfinite(value))
        lines.fail("expected a finite number, found '" + std::string(word) + "'");
    return value;
}

// One corner of a face: "v", "v/vt", "v//vn" or "v/vt/vn"; only v is kept. Negative indices
// count back from the last vertex read so far.
int obj_corner(std::string_view word, size_t vertex_count, const ObjLines& lines) {
    std::string_view index = word.substr(0, word.find('/'));
    int64_t i = 0;
    auto [end, ec] = std::from_chars(index.data(), index.data() + index.size(), i);
    if (ec != std::errc() || end != index.data() + index.size() || i == 0) {
        lines.fail("expected a vertex index (1, 2, ... or -1, -2, ...), found '" +
                   std::string(word) + "'");
    }
    int64_t zero_based = i > 0 ? i - 1 : static_cast<int64_t>(vertex_count) + i;
    if (zero_based < 0 || zero_based >= static_cast<int64_t>(vertex_count)) {
        lines.fail("a face refers to vertex " + std::string(index) +
                   ", which does not exist (there are " + std::to_string(vertex_count) +
                   " vertices so far)");
    }
    return static_cast<int>(zero_based);
}

// The counting scan of count_mesh_file: a state per byte, so lines may span reads; lines
// that are neither v nor f are skipped with memchr.
class ObjCounter {
  public:
    void feed(const char* p, size_t n) {
        const char* end = p + n;
        while (p < end) {
            if (state_ == State::Skip) {
                const char* eol = static_cast<const char*>(std::memchr(p, '\n', size_t(end - p)));
                if (!eol) return;
                p = eol + 1;
                state_ = State::Start;
                continue;
            }
            if (state_ == State::Face) {
                // The bulk of a mesh file: its face lines. Word starts are counted over the
                // line up to its end or a comment, in a loop without branches.
                const char* eol = static_cast<const char*>(std::memchr(p, '\n', size_t(end - p)));
                const char* stop = eol ? eol : end;
                if (const void* hash = std::memchr(p, '#', size_t(stop - p)))
                    stop = static_cast<const char*>(hash);
                if (p < stop) {
                    uint64_t starts = !is_blank(*p) && !in_word_;
                    for (const char* q = p + 1; q < stop; ++q)
                        starts += uint64_t(!is_blank(q[0]) & is_blank(q[-1]));
                    words_ += starts;
                    in_word_ = !is_blank(stop[-1]);
                }
                p = stop;
                if (p == end) return;
                if (*p++ == '#') {
                    add_face();
                    state_ = State::Skip;
                } else {
                    end_line();
                }
                continue;
            }
            char c = *p++;
            if (c == '\n') {
                end_line();
                continue;
            }
            bool blank = is_blank(c);
            switch (state_) {
                case State::Start:
                    if (blank) break;
                    keyword_ = c;
                    state_ = c == 'v' || c == 'f' ? State::Keyword : State::Skip;
                    break;
                case State::Keyword:
                    if (!blank) {
                        state_ = State::Skip;  // vt, vn, fo, ...
                    } else if (keyword_ == 'v') {
                        ++counts_.vertices;
                        state_ = State::Skip;
                    } else {
                        state_ = State::Face;
                        words_ = 0;
                        in_word_ = false;
                    }
                    break;
                case State::Face:
                case State::Skip:
                    break;
            }
        }
    }
    MeshFileCounts finish() {
        end_line();
        return counts_;
    }

  private:
    enum class State { Start, Keyword, Face, Skip };
    static bool is_blank(char c) {
        return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
    }
    void add_face() {
        if (words_ >= 3) counts_.triangles += words_ - 2;
        words_ = 0;
    }
    void end_line() {
        if (state_ == State::Face) add_face();
        state_ = State::Start;
    }
    State state_ = State::Start;
    char keyword_ = 0;
    uint64_t words_ = 0;
    bool in_word_ = false;
    MeshFileCounts counts_;
};

// The file at `path` opened for reading, after the checks read_file_limited makes; its size.
std::ifstream open_limited(const std::string& path, uint64_t& size) {
    std::error_code ec;
    auto status = std::filesystem::status(path, ec);
    if (ec || !std::filesystem::exists(status))
        throw MeshError(path + ": cannot open file (" + std::strerror(ENOENT) + ")");
    if (!std::filesystem::is_regular_file(status)) throw MeshError(path + ": not a regular file");
    size = std::filesystem::file_size(path, ec);
    if (ec) throw MeshError(path + ": cannot read the file's size");
    if (size > kMaxMeshFileBytes) {
        throw MeshError(path + ": the file is " + format_bytes(double(size)) + "; the limit is " +
                        format_bytes(double(kMaxMeshFileBytes)));
    }
    std::ifstream in(path, std::ios::binary);
    if (!in) throw MeshError(path + ": cannot open file (" + std::strerror(errno) + ")");
    return in;
}

// A PLY header longer than this is not looked for before the file is read.
constexpr size_t kMaxCountedPlyHeader = size_t(1) << 20;

// The counts from the start of a PLY file of `size` bytes (`head`: all of it when `complete`),
// or nothing if its header goes on past `head`. Only whole lines are read, as the reader reads
// them, so an error here is the reader's error.
std::optional<MeshFileCounts> count_ply_head(std::string head, uint64_t size, bool complete,
                                             const std::string& name) {
    if (!complete) head.resize(head.rfind('\n') + 1);  // npos + 1 = 0: no whole line yet
    bool ran_out = false;
    PlyHeader header = parse_ply_header(head, name, complete ? nullptr : &ran_out);
    if (ran_out) return std::nullopt;
    PlyLayout layout = ply_layout(header, size - header.data_offset, name);
    return MeshFileCounts{layout.vertex->count, layout.face->count};
}

MeshFileCounts count_ply_file(const std::string& path) {
    uint64_t size = 0;
    std::ifstream in = open_limited(path, size);
    std::string head;
    char buffer[1 << 16];
    while (in && head.size() < kMaxCountedPlyHeader) {
        in.read(buffer, sizeof buffer);
        head.append(buffer, size_t(in.gcount()));
        if (auto counts = count_ply_head(head, size, head.size() >= size, path)) return *counts;
    }
    // No header found this early: the reader reports what is wrong when it reads the file.
    return {};
}

MeshFileCounts count_obj_file(const std::string& path) {
    uint64_t size = 0;
    std::ifstream in = open_limited(path, size);
    ObjCounter counter;
    std::vector<char> buffer(size_t(1) << 20);
    while (in) {
        in.read(buffer.data(), std::streamsize(buffer.size()));
        counter.feed(buffer.data(), size_t(in.gcount()));
    }
    if (in.bad()) throw MeshError(path + ": read error");
    return counter.finish();
}

}  // namespace

MeshShape parse_ply(const std::string& bytes, const std::string& name) {
    PlyHeader header = parse_ply_header(bytes, name);
    if (header.format == PlyFormat::Ascii) {
        PlyAsciiSource source(bytes, header.data_offset, header.data_line, name);
        return read_ply_body(header, source, bytes.size() - header.data_offset, name);
    }
    PlyBinarySource source(bytes, header.data_offset, header.format == PlyFormat::BinaryBigEndian,
                           name);
    return read_ply_body(header, source, bytes.size() - header.data_offset, name);
}

MeshShape load_ply(const std::string& path) { return parse_ply(read_file_bytes(path), path); }

MeshShape parse_obj(const std::string& bytes, const std::string& name) {
    MeshShape mesh;
    mesh.source = name;
    ObjLines lines(bytes, name);
    std::string_view line;
    std::vector<int> polygon;
    while (lines.next(line)) {
        auto words = split_words(line);
        if (words.empty()) continue;
        std::string_view keyword = words[0];
        if (keyword == "v") {
            // "v x y z", with an optional w or an optional RGB colour after it.
            if (words.size() != 4 && words.size() != 5 && words.size() != 7) {
                lines.fail("expected 'v x y z' (optionally followed by w or by r g b)");
            }
            if (mesh.vertices.size() >= static_cast<size_t>(std::numeric_limits<int>::max())) {
                lines.fail("too many vertices");
            }
            Vec3 v(obj_number(words[1], lines), obj_number(words[2], lines),
                   obj_number(words[3], lines));
            for (size_t k = 4; k < words.size(); ++k) obj_number(words[k], lines);
            mesh.vertices.push_back(v);
        } else if (keyword == "f") {
            if (words.size() < 4) lines.fail("a face needs at least 3 vertices");
            polygon.clear();
            for (size_t k = 1; k < words.size(); ++k) {
                polygon.push_back(obj_corner(words[k], mesh.vertices.size(), lines));
            }
            // A fan is exact for the convex polygons exporters write.
            for (size_t k = 2; k < polygon.size(); ++k) {
                mesh.triangles.push_back({polygon[0], polygon[k - 1], polygon[k]});
            }
        } else if (std::find(std::begin(kObjIgnored), std::end(kObjIgnored), keyword) ==
                   std::end(kObjIgnored)) {
            std::string shown(keyword.substr(0, 40));
            for (char& c : shown) {
                if (!std::isprint(static_cast<unsigned char>(c))) c = '?';
            }
            lines.fail("unknown OBJ statement '" + shown + "'");
        }
    }
    if (mesh.triangles.empty()) throw MeshError(name + ": the file contains no faces");
    return mesh;
}

MeshShape load_obj(const std::string& path) { return parse_obj(read_file_bytes(path), path); }

MeshShape load_mesh(const std::string& path) {
    std::string ext = lower_extension(path);
    if (ext == ".obj") return load_obj(path);
    if (ext == ".ply") return load_ply(path);
    throw MeshError(path + ": unsupported mesh format '" + ext + "'; expected .obj or .ply");
}

MeshFileCounts count_obj(const std::string& bytes) {
    ObjCounter counter;
    counter.feed(bytes.data(), bytes.size());
    return counter.finish();
}

MeshFileCounts count_ply(const std::string& bytes, const std::string& name) {
    return *count_ply_head(bytes, bytes.size(), true, name);
}

MeshFileCounts count_mesh_file(const std::string& path) {
    std::string ext = lower_extension(path);
    if (ext == ".obj") return count_obj_file(path);
    if (ext == ".ply") return count_ply_file(path);
    throw MeshError(path + ": unsupported mesh format '" + ext + "'; expected .obj or .ply");
}

}  // namespace penumbra
