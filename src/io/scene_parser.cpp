#include "io/scene_parser.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string_view>
#include <unordered_set>
#include <vector>

#include "io/input_limits.h"
#include "io/mesh_io.h"

namespace penumbra {
namespace {

// ---------------------------------------------------------------------------------------------
// A JSON tree that remembers where each value and key starts. nlohmann::json keeps no source
// positions, so we build this from nlohmann's SAX events instead.

struct JsonMember;

struct JsonValue {
    enum class Kind { Null, Bool, Number, String, Array, Object };
    Kind kind = Kind::Null;
    size_t offset = 0;  // byte offset of the value's first character
    bool boolean = false;
    double number = 0;
    // Exact integer value when the literal was an integer (doubles lose seeds above 2^53).
    std::optional<int64_t> integer;
    std::optional<uint64_t> unsigned_integer;
    std::string string;
    std::vector<JsonValue> items;
    std::vector<JsonMember> members;
};

struct JsonMember {
    std::string key;
    size_t key_offset = 0;
    JsonValue value;
};

// The lexer reads one character at a time through this iterator, so `consumed` is the exact
// number of bytes read when each SAX event fires.
class CountingIterator {
  public:
    using iterator_category = std::input_iterator_tag;
    using value_type = char;
    using difference_type = std::ptrdiff_t;
    using pointer = const char*;
    using reference = const char&;

    CountingIterator(const char* p, size_t* consumed) : p_(p), consumed_(consumed) {}
    reference operator*() const { return *p_; }
    CountingIterator& operator++() {
        ++p_;
        ++*consumed_;
        return *this;
    }
    CountingIterator operator++(int) {
        CountingIterator old = *this;
        ++*this;
        return old;
    }
    bool operator==(const CountingIterator& o) const { return p_ == o.p_; }
    bool operator!=(const CountingIterator& o) const { return p_ != o.p_; }

  private:
    const char* p_;
    size_t* consumed_;
};

struct JsonSyntaxError {
    size_t offset = 0;
    std::string path;
    std::string message;
};

std::string member_path(const std::string& parent, const std::string& key) {
    return parent.empty() ? key : parent + "." + key;
}
std::string item_path(const std::string& parent, size_t index) {
    return parent + "[" + std::to_string(index) + "]";
}

class TreeBuilder : public nlohmann::json_sax<nlohmann::json> {
  public:
    TreeBuilder(const std::string& text, const size_t& consumed)
        : text_(text), consumed_(consumed) {}

    bool null() override { return add(JsonValue::Kind::Null) != nullptr; }
    bool boolean(bool b) override {
        JsonValue* v = add(JsonValue::Kind::Bool);
        if (!v) return false;
        v->boolean = b;
        return true;
    }
    bool number_integer(number_integer_t n) override {
        JsonValue* v = add(JsonValue::Kind::Number);
        if (!v) return false;
        v->number = static_cast<double>(n);
        v->integer = n;
        if (n >= 0) v->unsigned_integer = static_cast<uint64_t>(n);
        return true;
    }
    bool number_unsigned(number_unsigned_t n) override {
        JsonValue* v = add(JsonValue::Kind::Number);
        if (!v) return false;
        v->number = static_cast<double>(n);
        v->unsigned_integer = n;
        if (n <= static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) {
            v->integer = static_cast<int64_t>(n);
        }
        return true;
    }
    bool number_float(number_float_t x, const string_t&) override {
        JsonValue* v = add(JsonValue::Kind::Number);
        if (v) v->number = x;
        return v != nullptr;
    }
    bool string(string_t& s) override {
        JsonValue* v = add(JsonValue::Kind::String);
        if (v) v->string = std::move(s);
        return v != nullptr;
    }
    bool binary(binary_t&) override { return false; }  // never produced by the JSON reader
    bool start_object(std::size_t) override { return open(JsonValue::Kind::Object); }
    bool end_object() override {
        last_end_ = consumed_;
        stack_.pop_back();
        return true;
    }
    bool start_array(std::size_t) override { return open(JsonValue::Kind::Array); }
    bool end_array() override {
        last_end_ = consumed_;
        stack_.pop_back();
        return true;
    }
    bool key(string_t& k) override {
        size_t offset = token_start();
        last_end_ = consumed_;
        if (!stack_.back().keys.insert(k).second) {
            error_ = {offset, member_path(path_of(stack_.size()), k), "duplicate key '" + k + "'"};
            return false;
        }
        pending_key_ = std::move(k);
        pending_key_offset_ = offset;
        has_pending_key_ = true;
        return true;
    }
    bool parse_error(std::size_t, const std::string&,
                     const nlohmann::detail::exception& ex) override {
        if (ex.id == 406) {
            // The only out_of_range the parser raises: a literal too large for a double.
            size_t start = token_start();
            size_t end = start;
            while (end < text_.size() &&
                   std::string_view("+-.eE0123456789").find(text_[end]) != std::string_view::npos) {
                ++end;
            }
            error_ = {start, next_path(),
                      "number " + text_.substr(start, end - start) +
                          " is out of range (every number must be finite)"};
            return false;
        }
        std::string message = ex.what();
        // Drop nlohmann's "[json.exception...] parse error at line L, column C: " prefix; we
        // report the position in our own format.
        auto column = message.find("column ");
        auto colon = column == std::string::npos ? message.find("] ") : message.find(": ", column);
        if (colon != std::string::npos) message = message.substr(colon + 2);
        // Point at the offending character, or just past the text when it ended too soon.
        size_t offset = consumed_ == 0 ? 0 : consumed_ - 1;
        if (message.find("unexpected end of input") != std::string::npos) offset = text_.size();
        error_ = {std::min(offset, text_.size()), next_path(), "invalid JSON: " + message};
        return false;
    }

    JsonValue& root() { return root_; }
    const std::optional<JsonSyntaxError>& error() const { return error_; }

  private:
    // An open container keeps only its own step from its parent (a key or an index), not its
    // whole key path: full paths made deep nesting quadratic in time and memory. Paths are
    // built from the steps when a message needs one.
    struct Open {
        JsonValue* value;
        bool is_member = false;  // reached by a key (else by an index, or the root)
        std::string key;
        size_t index = 0;
        std::unordered_set<std::string> keys;  // an object's keys so far, for duplicates
    };

    // The key path of the container `depth` levels down (0 = outside the root).
    std::string path_of(size_t depth) const {
        std::string path;
        for (size_t i = 1; i < depth; ++i) {
            const Open& o = stack_[i];
            path = o.is_member ? member_path(path, o.key) : item_path(path, o.index);
        }
        return path;
    }

    bool open(JsonValue::Kind kind) {
        if (stack_.size() >= static_cast<size_t>(kMaxJsonDepth)) {
            error_ = {token_start(), next_path(),
                      "arrays and objects are nested more than " + std::to_string(kMaxJsonDepth) +
                          " deep (the limit)"};
            return false;
        }
        Open o;
        if (!stack_.empty()) {
            const Open& top = stack_.back();
            if (top.value->kind == JsonValue::Kind::Array) {
                o.index = top.value->items.size();
            } else {
                o.is_member = true;
                o.key = pending_key_;
            }
        }
        o.value = add(kind);
        if (!o.value) return false;
        stack_.push_back(std::move(o));
        return true;
    }

    // The current token began at the first character after the previous event's last byte that
    // is not whitespace or a separator (the lexer's one-byte lookahead after a number is
    // always one of those, so it never swallows the next token's start).
    size_t token_start() const {
        size_t i = last_end_;
        while (i < consumed_ &&
               std::string_view(" \t\r\n,:").find(text_[i]) != std::string_view::npos) {
            ++i;
        }
        return i;
    }

    std::string next_path() const {
        if (stack_.empty()) return "";
        const Open& top = stack_.back();
        std::string path = path_of(stack_.size());
        if (top.value->kind == JsonValue::Kind::Array) {
            return item_path(path, top.value->items.size());
        }
        // Between members (e.g. a syntax error after a value) the object itself is the place.
        return has_pending_key_ ? member_path(path, pending_key_) : path;
    }

    // Null (with the error set) past the value limit.
    JsonValue* add(JsonValue::Kind kind) {
        size_t offset = token_start();
        if (++values_ > kMaxJsonValues) {
            error_ = {offset, next_path(),
                      "more than " + std::to_string(kMaxJsonValues) +
                          " JSON values (the limit); put large meshes in OBJ or PLY files"};
            return nullptr;
        }
        last_end_ = consumed_;
        JsonValue* v = nullptr;
        if (stack_.empty()) {
            v = &root_;
        } else if (stack_.back().value->kind == JsonValue::Kind::Array) {
            v = &stack_.back().value->items.emplace_back();
        } else {
            JsonMember& m = stack_.back().value->members.emplace_back();
            m.key = std::move(pending_key_);
            m.key_offset = pending_key_offset_;
            has_pending_key_ = false;
            v = &m.value;
        }
        v->kind = kind;
        v->offset = offset;
        return v;
    }

    const std::string& text_;
    const size_t& consumed_;
    size_t last_end_ = 0;
    JsonValue root_;
    // Containers being filled. Pointers stay valid: a container's parent gets no new children
    // until the container is closed.
    std::vector<Open> stack_;
    std::string pending_key_;
    size_t pending_key_offset_ = 0;
    bool has_pending_key_ = false;
    size_t values_ = 0;
    std::optional<JsonSyntaxError> error_;
};

// ---------------------------------------------------------------------------------------------
// Validation helpers: every error carries the value's position and key path.

struct Field {
    const JsonValue* value;
    std::string path;
};

std::string describe(const JsonValue& v) {
    switch (v.kind) {
        case JsonValue::Kind::Null:
            return "null";
        case JsonValue::Kind::Bool:
            return v.boolean ? "true" : "false";
        case JsonValue::Kind::Number:
            return "a number";
        case JsonValue::Kind::String:
            return "a string";
        case JsonValue::Kind::Array:
            return "an array of " + std::to_string(v.items.size()) +
                   (v.items.size() == 1 ? " element" : " elements");
        case JsonValue::Kind::Object:
            return "an object";
    }
    return "?";
}

std::string format_number(double x) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.10g", x);
    return buffer;
}

std::string join(const std::vector<std::string>& words) {
    std::string out;
    for (const std::string& w : words) out += (out.empty() ? "" : ", ") + w;
    return out;
}

class Context {
  public:
    Context(const std::string& file, const std::string& text) : file_(file), text_(&text) {
        line_starts_.push_back(0);
        for (size_t i = 0; i < text.size(); ++i) {
            if (text[i] == '\n') line_starts_.push_back(i + 1);
        }
    }

    // "FILE:LINE:COL" of a byte offset; columns count characters, not bytes, so they match
    // what an editor shows.
    std::string location(size_t offset) const {
        auto it = std::upper_bound(line_starts_.begin(), line_starts_.end(), offset);
        size_t line = static_cast<size_t>(it - line_starts_.begin());
        size_t column = 1;
        size_t i = line_starts_[line - 1];
        if (i == 0 && text_->starts_with("\xEF\xBB\xBF")) i = 3;  // editors do not show a BOM
        for (; i < offset && i < text_->size(); ++i) {
            if ((static_cast<unsigned char>((*text_)[i]) & 0xC0) != 0x80) ++column;
        }
        return file_ + ":" + std::to_string(line) + ":" + std::to_string(column);
    }

    [[noreturn]] void fail(size_t offset, const std::string& path,
                           const std::string& message) const {
        throw SceneError(location(offset) + ": error: " + (path.empty() ? "top level" : path) +
                         ": " + message);
    }
    [[noreturn]] void fail(const Field& f, const std::string& message) const {
        fail(f.value->offset, f.path, message);
    }

    double number(const Field& f) const {
        if (f.value->kind != JsonValue::Kind::Number) {
            fail(f, "expected a number, found " + describe(*f.value));
        }
        return f.value->number;
    }
    double positive(const Field& f) const {
        double x = number(f);
        if (!(x > 0)) fail(f, "expected a positive number, found " + format_number(x));
        return x;
    }
    double at_least(const Field& f, double lo) const {
        double x = number(f);
        if (x < lo) {
            fail(f, "expected a number >= " + format_number(lo) + ", found " + format_number(x));
        }
        return x;
    }
    int64_t integer(const Field& f, int64_t lo, int64_t hi) const {
        double x = number(f);
        if (!f.value->integer) {
            fail(f, "expected an integer, found " + format_number(x));
        }
        int64_t n = *f.value->integer;
        if (n < lo || n > hi) {
            fail(f, "expected an integer " +
                        (hi == std::numeric_limits<int>::max()
                             ? ">= " + std::to_string(lo)
                             : "in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]") +
                        ", found " + std::to_string(n));
        }
        return n;
    }
    int int_at_least(const Field& f, int lo) const {
        return static_cast<int>(integer(f, lo, std::numeric_limits<int>::max()));
    }
    uint64_t unsigned_integer(const Field& f) const {
        double x = number(f);
        if (!f.value->unsigned_integer) {
            fail(f, "expected a non-negative integer, found " + format_number(x));
        }
        return *f.value->unsigned_integer;
    }
    bool boolean(const Field& f) const {
        if (f.value->kind != JsonValue::Kind::Bool) {
            fail(f, "expected true or false, found " + describe(*f.value));
        }
        return f.value->boolean;
    }
    std::string string(const Field& f) const {
        if (f.value->kind != JsonValue::Kind::String) {
            fail(f, "expected a string, found " + describe(*f.value));
        }
        return f.value->string;
    }
    std::vector<Field> array(const Field& f, const std::string& of = "") const {
        if (f.value->kind != JsonValue::Kind::Array) {
            fail(f, "expected an array" + of + ", found " + describe(*f.value));
        }
        std::vector<Field> items;
        for (size_t i = 0; i < f.value->items.size(); ++i) {
            items.push_back({&f.value->items[i], item_path(f.path, i)});
        }
        return items;
    }
    // Every vector (point, direction or scale) has components within +-kMaxCoordinate, the
    // range Embree's single-precision intersection handles (docs/scene-format.md, "Limits").
    Vec3 vec3(const Field& f) const {
        if (f.value->kind != JsonValue::Kind::Array || f.value->items.size() != 3) {
            fail(f, "expected an array of 3 numbers, found " + describe(*f.value));
        }
        auto items = array(f);
        Vec3 v;
        for (int i = 0; i < 3; ++i) {
            v[i] = number(items[i]);
            if (!(std::abs(v[i]) <= kMaxCoordinate)) {
                fail(items[i], "expected a coordinate in [-" + format_number(kMaxCoordinate) +
                                   ", " + format_number(kMaxCoordinate) + "] (the limit), found " +
                                   format_number(v[i]));
            }
        }
        return v;
    }
    Vec3 nonzero_vec3(const Field& f) const {
        Vec3 v = vec3(f);
        if (v == Vec3(0)) fail(f, "expected a nonzero vector, found [0, 0, 0]");
        if (!(length(v) >= kMinSize)) {
            fail(f, "expected a vector of length at least " + format_number(kMinSize) +
                        ", found length " + format_number(length(v)));
        }
        return v;
    }
    // A radius or other length: in [kMinSize, kMaxCoordinate].
    double size(const Field& f) const {
        double x = positive(f);
        if (!(x >= kMinSize && x <= kMaxCoordinate)) {
            fail(f, "expected a size in [" + format_number(kMinSize) + ", " +
                        format_number(kMaxCoordinate) + "] (the limit), found " + format_number(x));
        }
        return x;
    }
    // RGB with each component in [lo, hi]; errors point at the offending component.
    Rgb rgb(const Field& f, double lo, double hi) const {
        if (f.value->kind != JsonValue::Kind::Array || f.value->items.size() != 3) {
            fail(f, "expected an array of 3 numbers (RGB), found " + describe(*f.value));
        }
        auto items = array(f);
        Rgb c;
        for (int i = 0; i < 3; ++i) {
            c[i] = number(items[i]);
            if (c[i] < lo || c[i] > hi) {
                fail(items[i], "expected a value in " +
                                   (std::isinf(hi) ? "[" + format_number(lo) + ", inf)"
                                                   : "[" + format_number(lo) + ", " +
                                                         format_number(hi) + "]") +
                                   ", found " + format_number(c[i]));
            }
        }
        return c;
    }
    template <size_t N>
    std::array<Vec3, N> points(const Field& f) const {
        std::string expected = " of " + std::to_string(N) + " points";
        auto items = array(f, expected);
        if (items.size() != N)
            fail(f, "expected an array" + expected + ", found " + describe(*f.value));
        std::array<Vec3, N> out;
        for (size_t i = 0; i < N; ++i) out[i] = vec3(items[i]);
        return out;
    }
    template <typename T>
    T choice(const Field& f, const std::string& what,
             const std::vector<std::pair<std::string, T>>& options) const {
        std::string name = string(f);
        std::vector<std::string> names;
        for (const auto& [n, value] : options) {
            if (n == name) return value;
            names.push_back(n);
        }
        fail(f, "unknown " + what + " '" + name + "'; expected one of: " + join(names));
    }

  private:
    std::string file_;
    const std::string* text_;
    std::vector<size_t> line_starts_;
};

// An object whose keys are checked against an allowed list: typos are errors, not ignored.
class ObjectReader {
  public:
    ObjectReader(const Context& ctx, const Field& f) : ctx_(ctx), field_(f) {
        if (f.value->kind != JsonValue::Kind::Object) {
            ctx.fail(f, "expected an object, found " + describe(*f.value));
        }
    }

    void allow(const std::vector<std::string>& keys) const {
        for (const JsonMember& m : field_.value->members) {
            if (std::find(keys.begin(), keys.end(), m.key) == keys.end()) {
                ctx_.fail(m.key_offset, member_path(field_.path, m.key),
                          "unknown key '" + m.key + "'; expected one of: " + join(keys));
            }
        }
    }

    std::optional<Field> optional(const std::string& key) const {
        for (const JsonMember& m : field_.value->members) {
            if (m.key == key) return Field{&m.value, member_path(field_.path, key)};
        }
        return std::nullopt;
    }
    // Missing keys are reported at the object's opening brace.
    Field require(const std::string& key) const {
        if (auto f = optional(key)) return *f;
        ctx_.fail(field_.value->offset, member_path(field_.path, key),
                  "missing required key '" + key + "'");
    }
    bool has(const std::string& key) const { return optional(key).has_value(); }

    // Reads "type" from an object whose other keys depend on it. `keys_by_type` lists every
    // key allowed for each type besides `common`.
    std::string type(
        const std::string& what, const std::vector<std::string>& common,
        const std::vector<std::pair<std::string, std::vector<std::string>>>& keys_by_type) const {
        std::vector<std::string> names;
        for (const auto& [name, keys] : keys_by_type) names.push_back(name);
        auto type_field = optional("type");
        if (!type_field) {
            // With no type, a key known to no type is the more useful report (often "tpye").
            std::vector<std::string> all = common;
            for (const auto& [name, keys] : keys_by_type) {
                for (const std::string& k : keys) {
                    if (std::find(all.begin(), all.end(), k) == all.end()) all.push_back(k);
                }
            }
            allow(all);
            require("type");
        }
        std::string type = ctx_.string(*type_field);
        for (const auto& [name, keys] : keys_by_type) {
            if (name != type) continue;
            std::vector<std::string> allowed = common;
            allowed.insert(allowed.end(), keys.begin(), keys.end());
            allow(allowed);
            return type;
        }
        ctx_.fail(*type_field,
                  "unknown " + what + " type '" + type + "'; expected one of: " + join(names));
    }

    const Field& field() const { return field_; }

  private:
    const Context& ctx_;
    Field field_;
};

// ---------------------------------------------------------------------------------------------
// Scene sections

constexpr double kMinIor = 0.01, kMaxIor = 100;  // beyond these Fresnel is all reflection
constexpr double kDegenerateRatio = 1e-10;       // |cross| / longest edge^2 below this: no area
constexpr double kCoplanarTolerance = 1e-5;      // relative to the polygon's widest span
constexpr size_t kMaxPolygonVertices = 1024;     // a polygon luminaire's corners

bool triangle_is_degenerate(Vec3 a, Vec3 b, Vec3 c) {
    double longest =
        std::max({length_squared(b - a), length_squared(c - b), length_squared(a - c)});
    return !(length(cross(b - a, c - a)) > kDegenerateRatio * longest);
}

Camera read_camera(const Context& ctx, const Field& f) {
    ObjectReader obj(ctx, f);
    obj.allow({"position", "look_at", "up", "fov", "width", "height"});
    Camera cam;
    cam.position = ctx.vec3(obj.require("position"));
    Field look_at = obj.require("look_at");
    cam.look_at = ctx.vec3(look_at);
    if (cam.look_at == cam.position) ctx.fail(look_at, "look_at must differ from position");
    Field up = obj.require("up");
    cam.up = ctx.nonzero_vec3(up);
    Vec3 forward = normalize(cam.look_at - cam.position);
    if (length(cross(forward, normalize(cam.up))) < 1e-6) {
        ctx.fail(up, "up must not be parallel to the view direction (look_at - position)");
    }
    Field fov = obj.require("fov");
    cam.fov_degrees = ctx.number(fov);
    if (!(cam.fov_degrees > 0 && cam.fov_degrees < 180)) {
        ctx.fail(fov, "expected a vertical field of view in degrees, 0 < fov < 180, found " +
                          format_number(cam.fov_degrees));
    }
    cam.width = ctx.int_at_least(obj.require("width"), 1);
    cam.height = ctx.int_at_least(obj.require("height"), 1);
    return cam;
}

Material read_material(const Context& ctx, const Field& f) {
    ObjectReader obj(ctx, f);
    std::string type = obj.type("material", {"name", "type"},
                                {{"diffuse", {"reflectance"}},
                                 {"mirror", {"reflectance"}},
                                 {"dielectric", {"ior", "tint"}}});
    Material m;
    Field name = obj.require("name");
    m.name = ctx.string(name);
    if (m.name.empty()) ctx.fail(name, "expected a non-empty name");
    if (type == "diffuse" || type == "mirror") {
        m.type = type == "diffuse" ? MaterialType::Diffuse : MaterialType::Mirror;
        m.reflectance = ctx.rgb(obj.require("reflectance"), 0, 1);
    } else {
        m.type = MaterialType::Dielectric;
        Field ior = obj.require("ior");
        m.ior = ctx.positive(ior);
        if (!(m.ior >= kMinIor && m.ior <= kMaxIor)) {
            ctx.fail(ior, "expected an index of refraction in [" + format_number(kMinIor) + ", " +
                              format_number(kMaxIor) + "], found " + format_number(m.ior));
        }
        if (auto tint = obj.optional("tint")) m.tint = ctx.rgb(*tint, 0, 1);
    }
    return m;
}

// Corners of a convex planar polygon in order, checked: no two consecutive corners coincide,
// they enclose an area, lie in one plane and turn one way. `what` names it in messages.
std::vector<Vec3> read_convex_polygon(const Context& ctx, const Field& f,
                                      const std::vector<Vec3>& p, const std::string& what) {
    const size_t k = p.size();
    double size = 0;
    for (size_t i = 0; i < k; ++i)
        for (size_t j = i + 1; j < k; ++j) size = std::max(size, length(p[j] - p[i]));
    for (size_t i = 0; i < k; ++i) {
        if (!(length(p[(i + 1) % k] - p[i]) > kDegenerateRatio * size)) {
            ctx.fail(f, "degenerate " + what + ": corners " + std::to_string(i) + " and " +
                            std::to_string((i + 1) % k) + " coincide");
        }
    }
    // Newell's normal weighs all corners, so no single corner's error dominates.
    Vec3 n;
    for (size_t i = 0; i < k; ++i) n += cross(p[i], p[(i + 1) % k]);
    if (!(length(n) > kDegenerateRatio * size * size)) {
        ctx.fail(f, "degenerate " + what + ": the corners enclose no area");
    }
    n = normalize(n);
    Vec3 centroid;
    for (Vec3 q : p) centroid += q;
    centroid = centroid / double(k);
    for (size_t i = 0; i < k; ++i) {
        double off = std::abs(dot(p[i] - centroid, n));
        if (off > kCoplanarTolerance * size) {
            ctx.fail(f, "the corners are not coplanar: corner " + std::to_string(i) + " is " +
                            format_number(off) + " from their mean plane");
        }
    }
    for (size_t i = 0; i < k; ++i) {
        Vec3 a = p[i], b = p[(i + 1) % k], c = p[(i + 2) % k];
        double turn = dot(cross(b - a, c - b), n);
        if (std::abs(turn) <= kDegenerateRatio * size * size) {
            ctx.fail(f, "degenerate " + what + ": corners " + std::to_string(i) + ", " +
                            std::to_string((i + 1) % k) + " and " + std::to_string((i + 2) % k) +
                            " are collinear");
        }
        if (turn < 0) {
            ctx.fail(f,
                     "the " + what + " is not convex (or its corners are not in order around it)");
        }
    }
    // A star's corners all turn one way yet wind round twice: its edges' angles sum to
    // more than one turn.
    double winding = 0;
    for (size_t i = 0; i < k; ++i) {
        Vec3 a = p[(i + 1) % k] - p[i], b = p[(i + 2) % k] - p[(i + 1) % k];
        winding += std::atan2(dot(cross(a, b), n), dot(a, b));
    }
    if (winding > 2 * kPi * 1.5) {
        ctx.fail(f, "the " + what + " is not convex: its edges wind round more than once");
    }
    return p;
}

Luminaire read_luminaire(const Context& ctx, const Field& f) {
    ObjectReader obj(ctx, f);
    std::string type = obj.type("luminaire", {"type"},
                                {{"sphere", {"center", "radius", "power"}},
                                 {"quad", {"corners", "power", "two_sided"}},
                                 {"disc", {"center", "normal", "radius", "power", "two_sided"}},
                                 {"polygon", {"vertices", "power", "two_sided"}}});
    Rgb power = ctx.rgb(obj.require("power"), 0, kMaxPower);
    bool two_sided = false;
    if (auto t = obj.optional("two_sided")) two_sided = ctx.boolean(*t);
    if (type == "sphere") {
        SphereLuminaire s;
        s.center = ctx.vec3(obj.require("center"));
        s.radius = ctx.size(obj.require("radius"));
        s.power = power;
        return s;
    }
    if (type == "quad") {
        Field corners = obj.require("corners");
        auto c = ctx.points<4>(corners);
        QuadLuminaire q;
        auto v = read_convex_polygon(ctx, corners, {c.begin(), c.end()}, "quad");
        std::copy(v.begin(), v.end(), q.corners.begin());
        q.power = power;
        q.two_sided = two_sided;
        return q;
    }
    if (type == "disc") {
        DiscLuminaire d;
        d.center = ctx.vec3(obj.require("center"));
        d.normal = normalize(ctx.nonzero_vec3(obj.require("normal")));
        d.radius = ctx.size(obj.require("radius"));
        d.power = power;
        d.two_sided = two_sided;
        return d;
    }
    Field vertices = obj.require("vertices");
    auto items = ctx.array(vertices, " of points");
    if (items.size() < 3 || items.size() > kMaxPolygonVertices) {
        ctx.fail(vertices, "expected an array of 3 to " + std::to_string(kMaxPolygonVertices) +
                               " points, found " + describe(*vertices.value));
    }
    std::vector<Vec3> points;
    for (const Field& item : items) points.push_back(ctx.vec3(item));
    PolygonLuminaire p;
    p.vertices = read_convex_polygon(ctx, vertices, points, "polygon");
    p.power = power;
    p.two_sided = two_sided;
    return p;
}

QuadShape read_quad(const Context& ctx, const Field& f) {
    QuadShape q;
    auto c = ctx.points<4>(f);
    auto v = read_convex_polygon(ctx, f, {c.begin(), c.end()}, "quad");
    std::copy(v.begin(), v.end(), q.corners.begin());
    return q;
}

// Scale, then rotate (Rodrigues about a unit axis), then translate.
struct Transform {
    Vec3 scale{1};
    Vec3 axis{0, 1, 0};
    double radians = 0;
    Vec3 translate;

    Vec3 apply(Vec3 p) const {
        p = p * scale;
        double c = std::cos(radians), s = std::sin(radians);
        p = p * c + cross(axis, p) * s + axis * (dot(axis, p) * (1 - c));
        return p + translate;
    }
};

Transform read_transform(const Context& ctx, const Field& f) {
    ObjectReader obj(ctx, f);
    obj.allow({"translate", "scale", "rotate"});
    Transform t;
    if (auto tr = obj.optional("translate")) t.translate = ctx.vec3(*tr);
    if (auto sc = obj.optional("scale")) {
        if (sc->value->kind == JsonValue::Kind::Number) {
            t.scale = Vec3(ctx.number(*sc));
        } else if (sc->value->kind == JsonValue::Kind::Array) {
            t.scale = ctx.vec3(*sc);
        } else {
            ctx.fail(*sc,
                     "expected a number or an array of 3 numbers, found " + describe(*sc->value));
        }
        if (t.scale.x == 0 || t.scale.y == 0 || t.scale.z == 0) {
            ctx.fail(*sc, "scale must be nonzero in every axis (it would flatten the mesh)");
        }
    }
    if (auto rot = obj.optional("rotate")) {
        ObjectReader r(ctx, *rot);
        r.allow({"axis", "degrees"});
        t.axis = normalize(ctx.nonzero_vec3(r.require("axis")));
        t.radians = ctx.number(r.require("degrees")) * kPi / 180;
    }
    return t;
}

MeshShape read_inline_mesh(const Context& ctx, const ObjectReader& obj) {
    MeshShape mesh;
    mesh.source = "inline";
    Field vertices = obj.require("vertices");
    for (const Field& v : ctx.array(vertices, " of points")) mesh.vertices.push_back(ctx.vec3(v));
    Field triangles = obj.require("triangles");
    int count = static_cast<int>(mesh.vertices.size());
    for (const Field& tri : ctx.array(triangles, " of index triples")) {
        if (tri.value->kind != JsonValue::Kind::Array || tri.value->items.size() != 3) {
            ctx.fail(tri, "expected an array of 3 vertex indices, found " + describe(*tri.value));
        }
        std::array<int, 3> t;
        auto idx = ctx.array(tri);
        for (int k = 0; k < 3; ++k) {
            ctx.integer(idx[k], std::numeric_limits<int64_t>::min(),
                        std::numeric_limits<int64_t>::max());
            int64_t i = *idx[k].value->integer;
            if (i < 0 || i >= count) {
                ctx.fail(idx[k], "vertex index " + std::to_string(i) +
                                     " is out of range; 'vertices' has " + std::to_string(count) +
                                     " points (indices 0 to " + std::to_string(count - 1) + ")");
            }
            t[k] = static_cast<int>(i);
        }
        mesh.triangles.push_back(t);
    }
    return mesh;
}

// Whether a mesh file is read, or only counted (count_mesh_file) for the limits.
enum class MeshFiles { Read, Count };

MeshShape read_mesh(const Context& ctx, const ObjectReader& obj, const std::string& base_dir,
                    MeshFiles files) {
    MeshShape mesh;
    auto file = obj.optional("file");
    Field where = file ? *file : obj.field();
    if (file) {
        if (obj.has("vertices") || obj.has("triangles")) {
            ctx.fail(*file, "give either 'file' or inline 'vertices' and 'triangles', not both");
        }
        std::string name = ctx.string(*file);
        std::filesystem::path path(name);
        if (path.is_relative() && !base_dir.empty()) path = std::filesystem::path(base_dir) / path;
        try {
            if (files == MeshFiles::Count) {
                MeshFileCounts counts = count_mesh_file(path.string());
                mesh.counted_vertices = counts.vertices;
                mesh.counted_triangles = counts.triangles;
            } else {
                auto t0 = std::chrono::steady_clock::now();
                mesh = load_mesh(path.string());
                mesh.load_seconds =
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            }
        } catch (const MeshError& e) {
            ctx.fail(*file, "cannot load mesh '" + name + "': " + e.what());
        }
        mesh.source = name;
        if (files == MeshFiles::Count) {
            if (auto t = obj.optional("transform")) read_transform(ctx, *t);
            return mesh;
        }
    } else {
        if (!obj.has("vertices") && !obj.has("triangles")) {
            ctx.fail(obj.field().value->offset, member_path(obj.field().path, "file"),
                     "missing required key 'file' (or inline 'vertices' and 'triangles')");
        }
        mesh = read_inline_mesh(ctx, obj);
        where = obj.require("triangles");
    }
    if (auto t = obj.optional("transform")) {
        Transform transform = read_transform(ctx, *t);
        for (Vec3& v : mesh.vertices) v = transform.apply(v);
    }
    // Files get the checks inline vertices get, after the transform that places them.
    for (size_t i = 0; i < mesh.vertices.size(); ++i) {
        const Vec3& v = mesh.vertices[i];
        if (!(max_abs_component(v) <= kMaxCoordinate)) {
            ctx.fail(where, "vertex " + std::to_string(i) + " (counting from 0) is at (" +
                                format_number(v.x) + ", " + format_number(v.y) + ", " +
                                format_number(v.z) +
                                ") after the transform; every coordinate must be in [-" +
                                format_number(kMaxCoordinate) + ", " +
                                format_number(kMaxCoordinate) + "] (the limit)");
        }
    }
    // Exported meshes often carry a few zero-area triangles; they add nothing, so drop them.
    std::erase_if(mesh.triangles, [&](const std::array<int, 3>& t) {
        return triangle_is_degenerate(mesh.vertices[t[0]], mesh.vertices[t[1]],
                                      mesh.vertices[t[2]]);
    });
    if (mesh.triangles.empty()) ctx.fail(where, "the mesh has no triangle with nonzero area");
    return mesh;
}

Shape read_shape(const Context& ctx, const Field& f, size_t index,
                 const std::vector<Material>& materials, const std::string& base_dir,
                 MeshFiles files) {
    ObjectReader obj(ctx, f);
    std::string type = obj.type("shape", {"type", "material", "name"},
                                {{"sphere", {"center", "radius"}},
                                 {"quad", {"corners"}},
                                 {"triangle", {"vertices"}},
                                 {"disc", {"center", "normal", "radius"}},
                                 {"cylinder", {"base", "top", "radius", "caps"}},
                                 {"mesh", {"file", "vertices", "triangles", "transform"}}});
    Shape shape;
    Field material = obj.require("material");
    std::string material_name = ctx.string(material);
    auto it = std::find_if(materials.begin(), materials.end(),
                           [&](const Material& m) { return m.name == material_name; });
    if (it == materials.end()) {
        std::vector<std::string> names;
        for (const Material& m : materials) names.push_back(m.name);
        ctx.fail(material, "unknown material '" + material_name + "'; " +
                               (names.empty() ? "no materials are defined"
                                              : "expected one of: " + join(names)));
    }
    shape.material = static_cast<int>(it - materials.begin());
    if (auto name = obj.optional("name")) {
        shape.name = ctx.string(*name);
    } else {
        shape.name = item_path("shapes", index);
    }

    if (type == "sphere") {
        SphereShape s;
        s.center = ctx.vec3(obj.require("center"));
        s.radius = ctx.size(obj.require("radius"));
        shape.geometry = s;
    } else if (type == "quad") {
        shape.geometry = read_quad(ctx, obj.require("corners"));
    } else if (type == "triangle") {
        Field vertices = obj.require("vertices");
        TriangleShape t;
        t.vertices = ctx.points<3>(vertices);
        if (triangle_is_degenerate(t.vertices[0], t.vertices[1], t.vertices[2])) {
            ctx.fail(vertices, "degenerate triangle: the vertices are collinear or coincide");
        }
        shape.geometry = t;
    } else if (type == "disc") {
        DiscShape d;
        d.center = ctx.vec3(obj.require("center"));
        d.normal = normalize(ctx.nonzero_vec3(obj.require("normal")));
        d.radius = ctx.size(obj.require("radius"));
        shape.geometry = d;
    } else if (type == "cylinder") {
        CylinderShape c;
        c.base = ctx.vec3(obj.require("base"));
        Field top = obj.require("top");
        c.top = ctx.vec3(top);
        if (!(length(c.top - c.base) >= kMinSize)) {
            ctx.fail(top, "top must be at least " + format_number(kMinSize) + " from base");
        }
        c.radius = ctx.size(obj.require("radius"));
        if (auto caps = obj.optional("caps")) c.caps = ctx.boolean(*caps);
        shape.geometry = c;
    } else {
        shape.geometry = read_mesh(ctx, obj, base_dir, files);
    }
    return shape;
}

// A render option's value as the option's type asks (scene/options.h): type errors here,
// range errors from check_option, both at the value's position.
OptionValue read_option(const Context& ctx, const Field& f, const OptionInfo& option) {
    switch (option.type) {
        case OptionType::Boolean:
            return ctx.boolean(f);
        case OptionType::Choice:
            return ctx.string(f);
        case OptionType::Unsigned:
            return ctx.unsigned_integer(f);
        case OptionType::Integer: {
            double x = ctx.number(f);
            if (!f.value->integer) ctx.fail(f, "expected an integer, found " + format_number(x));
            return *f.value->integer;
        }
        case OptionType::Number:
            return ctx.number(f);
    }
    ctx.fail(f, "unsupported option type");
}

// The "render" block: one key per render option, from the options table.
RenderSettings read_render(const Context& ctx, const Field& f) {
    ObjectReader obj(ctx, f);
    std::vector<std::string> names;
    for (const OptionInfo& option : render_options()) names.emplace_back(option.key);
    obj.allow(names);
    RenderSettings settings;
    for (const OptionInfo& option : render_options()) {
        auto field = obj.optional(std::string(option.key));
        if (!field) continue;
        OptionValue value = read_option(ctx, *field, option);
        if (std::string error = check_option(option, value); !error.empty())
            ctx.fail(*field, error);
        option.set(settings, value);
    }
    return settings;
}

JsonValue parse_json(const std::string& text, const Context& ctx) {
    size_t consumed = 0;
    TreeBuilder builder(text, consumed);
    CountingIterator first(text.data(), &consumed);
    CountingIterator last(text.data() + text.size(), &consumed);
    bool ok = nlohmann::json::sax_parse(first, last, &builder);
    if (!ok || builder.error()) {
        if (const auto& e = builder.error()) ctx.fail(e->offset, e->path, e->message);
        ctx.fail(0, "", "invalid JSON");
    }
    return std::move(builder.root());
}

}  // namespace

Scene parse_scene_string(const std::string& text, const std::string& virtual_path,
                         const BeforeMeshFiles& before_mesh_files) {
    if (text.size() > kMaxSceneFileBytes) {
        throw SceneError(virtual_path + ": error: the scene is " +
                         format_bytes(double(text.size())) + "; the limit is " +
                         format_bytes(double(kMaxSceneFileBytes)));
    }
    Context ctx(virtual_path, text);
    JsonValue root = parse_json(text, ctx);
    ObjectReader top(ctx, Field{&root, ""});
    top.allow({"camera", "materials", "luminaires", "shapes", "render"});

    Scene scene;
    scene.source_path = virtual_path;
    scene.camera = read_camera(ctx, top.require("camera"));

    std::map<std::string, const JsonValue*> first_definition;
    for (const Field& f : ctx.array(top.require("materials"), " of materials")) {
        Material m = read_material(ctx, f);
        const JsonValue* name = ObjectReader(ctx, f).require("name").value;
        auto [it, inserted] = first_definition.emplace(m.name, name);
        if (!inserted) {
            // Name the first definition too: in a long file it is the one that is hard to find.
            ctx.fail(Field{name, f.path + ".name"}, "duplicate material name '" + m.name +
                                                        "' (first defined at " +
                                                        ctx.location(it->second->offset) + ")");
        }
        scene.materials.push_back(std::move(m));
    }
    for (const Field& f : ctx.array(top.require("luminaires"), " of luminaires")) {
        scene.luminaires.push_back(read_luminaire(ctx, f));
    }
    if (auto render = top.optional("render")) scene.render = read_render(ctx, *render);
    std::string base_dir = std::filesystem::path(virtual_path).parent_path().string();
    auto shapes = ctx.array(top.require("shapes"), " of shapes");
    // With a hook, mesh files are first only counted, and read once it has seen the counts.
    MeshFiles first = before_mesh_files ? MeshFiles::Count : MeshFiles::Read;
    for (size_t i = 0; i < shapes.size(); ++i) {
        scene.shapes.push_back(read_shape(ctx, shapes[i], i, scene.materials, base_dir, first));
    }
    if (before_mesh_files) {
        before_mesh_files(scene);
        for (size_t i = 0; i < shapes.size(); ++i) {
            const auto* mesh = std::get_if<MeshShape>(&scene.shapes[i].geometry);
            if (mesh && mesh->vertices.empty())  // a file, counted: read it now
                scene.shapes[i] =
                    read_shape(ctx, shapes[i], i, scene.materials, base_dir, MeshFiles::Read);
        }
    }
    return scene;
}

Scene load_scene(const std::string& path, const BeforeMeshFiles& before_mesh_files) {
    std::string text, error;
    if (!read_file_limited(path, kMaxSceneFileBytes, text, error)) {
        throw SceneError(path + ": error: cannot read scene file: " + error);
    }
    return parse_scene_string(text, path, before_mesh_files);
}

}  // namespace penumbra
