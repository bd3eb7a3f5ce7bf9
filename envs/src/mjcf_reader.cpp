// The MJCF-subset reader: the project's models as an engine-neutral TaskModel, computed the way
// MuJoCo's compiler computes them (defaults and classes, angle units, fromto and axisangle frames,
// geom masses and inertias, inertiafromgeom, settotalmass), without MuJoCo.
#include <tinyxml2.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include "bcpo/envs/task_model.hpp"
#include "bcpo/error.hpp"

namespace bcpo::envs {

namespace {

using Attributes = std::map<std::string, std::string>;

// The defaults of one class: attributes per element kind.
struct DefaultClass {
  Attributes joint, geom, motor;
};

constexpr double kPi = std::numbers::pi;

// What each element may carry. Attributes that only MuJoCo's soft-contact solver or its renderer
// uses are accepted (and listed in the backends' READMEs); anything else is an error.
const std::set<std::string> kJointAttributes{
    "name",    "class",       "type",        "pos",         "axis",      "range",
    "limited", "damping",     "armature",    "stiffness",   "springref", "ref",
    "margin",  "solreflimit", "solimplimit", "frictionloss"};
const std::set<std::string> kGeomAttributes{
    "name",        "class",  "type",    "pos",    "quat",     "axisangle",
    "fromto",      "size",   "density", "mass",   "friction", "contype",
    "conaffinity", "condim", "margin",  "solref", "solimp",   "rgba"};
const std::set<std::string> kMotorAttributes{"name", "class",     "joint",
                                             "gear", "ctrlrange", "ctrllimited"};

class Reader {
 public:
  Reader(std::string_view xml, const std::string& file) : file_(file) {
    if (doc_.Parse(xml.data(), xml.size()) != tinyxml2::XML_SUCCESS) {
      throw Error(file_ + ":" + std::to_string(doc_.ErrorLineNum()) +
                  ": not well-formed XML: " + doc_.ErrorStr());
    }
  }

  TaskModel read() {
    const tinyxml2::XMLElement* root = doc_.RootElement();
    if (!root || std::string_view(root->Name()) != "mujoco")
      fail(root, "the root element must be <mujoco>");
    allow(root, {"model"});
    model_.file = file_;
    model_.name = text_or(root, "model", "");
    // The world body.
    ModelBody world;
    world.name = "world";
    world.source = where(root);
    model_.bodies.push_back(world);

    // Classes first: elements may come in any order, but MJCF files put <default> first and a
    // body refers to classes, so read every <default> before the world.
    for (auto* e = root->FirstChildElement(); e; e = e->NextSiblingElement()) {
      if (name_of(e) == "compiler")
        read_compiler(e);
    }
    for (auto* e = root->FirstChildElement(); e; e = e->NextSiblingElement()) {
      if (name_of(e) == "default")
        read_default(e, DefaultClass{}, true);
    }
    bool seen_world = false;
    for (auto* e = root->FirstChildElement(); e; e = e->NextSiblingElement()) {
      const std::string n = name_of(e);
      if (n == "compiler" || n == "default") {
        continue;
      } else if (n == "option") {
        read_option(e);
      } else if (n == "size") {
        allow(e, {"nstack"});  // MuJoCo's stack size: no physical meaning
      } else if (n == "worldbody") {
        if (seen_world)
          fail(e, "a second <worldbody>");
        seen_world = true;
        allow(e, {});
        read_children(e, 0);
      } else if (n == "actuator") {
        allow(e, {});
        actuator_elements_.push_back(e);
      } else if (n == "tendon") {
        allow(e, {});
        tendon_elements_.push_back(e);
      } else {
        fail(e, "<" + n + "> is not part of the MJCF subset this reader supports");
      }
    }
    if (!seen_world)
      fail(root, "has no <worldbody>");
    // Actuators and tendons name joints, which may be declared anywhere in the tree.
    for (auto* a : actuator_elements_)
      read_actuators(a);
    for (auto* t : tendon_elements_)
      read_tendons(t);
    finish_masses(root);
    compute_world_poses();
    return std::move(model_);
  }

 private:
  // ---- errors and attributes ----

  SourceLine where(const tinyxml2::XMLElement* e) const { return {file_, e ? e->GetLineNum() : 0}; }
  static std::string name_of(const tinyxml2::XMLElement* e) { return e->Name(); }

  [[noreturn]] void fail(const tinyxml2::XMLElement* e, const std::string& what) const {
    const std::string element = e ? "<" + std::string(e->Name()) + "> " : "";
    throw Error(where(e).where() + ": " + element + what);
  }

  void allow(const tinyxml2::XMLElement* e, const std::set<std::string>& allowed) const {
    for (auto* a = e->FirstAttribute(); a; a = a->Next()) {
      if (!allowed.count(a->Name())) {
        fail(e, std::string("attribute '") + a->Name() +
                    "' is not supported by the MJCF-subset reader");
      }
    }
  }

  static std::string text_or(const tinyxml2::XMLElement* e, const char* key,
                             const std::string& fallback) {
    const char* v = e->Attribute(key);
    return v ? std::string(v) : fallback;
  }

  // Element attributes over the class defaults.
  Attributes merged(const tinyxml2::XMLElement* e, const Attributes& defaults) const {
    Attributes out = defaults;
    for (auto* a = e->FirstAttribute(); a; a = a->Next())
      out[a->Name()] = a->Value();
    return out;
  }

  std::vector<double> numbers(const tinyxml2::XMLElement* e, const Attributes& attrs,
                              const std::string& key) const {
    std::vector<double> out;
    const auto it = attrs.find(key);
    if (it == attrs.end())
      return out;
    const std::string& s = it->second;
    std::size_t i = 0;
    while (i < s.size()) {
      while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i])))
        ++i;
      if (i == s.size())
        break;
      std::size_t j = i;
      while (j < s.size() && !std::isspace(static_cast<unsigned char>(s[j])))
        ++j;
      double v = 0;
      const auto [end, ec] = std::from_chars(s.data() + i, s.data() + j, v);
      if (ec != std::errc() || end != s.data() + j || !std::isfinite(v))
        fail(e, "attribute '" + key + "': '" + s.substr(i, j - i) + "' is not a finite number");
      out.push_back(v);
      i = j;
    }
    return out;
  }

  // Exactly `n` numbers (or between min_n and n).
  std::vector<double> vector_of(const tinyxml2::XMLElement* e, const Attributes& attrs,
                                const std::string& key, std::size_t n,
                                std::size_t min_n = 0) const {
    std::vector<double> v = numbers(e, attrs, key);
    if (min_n == 0)
      min_n = n;
    if (v.size() < min_n || v.size() > n) {
      fail(e, "attribute '" + key + "' needs " +
                  (min_n == n ? std::to_string(n)
                              : std::to_string(min_n) + " to " + std::to_string(n)) +
                  " numbers, got " + std::to_string(v.size()));
    }
    return v;
  }

  double scalar(const tinyxml2::XMLElement* e, const Attributes& attrs, const std::string& key,
                double fallback) const {
    if (!attrs.count(key))
      return fallback;
    return vector_of(e, attrs, key, 1)[0];
  }

  Vec3 vec3(const tinyxml2::XMLElement* e, const Attributes& attrs, const std::string& key,
            Vec3 fallback) const {
    if (!attrs.count(key))
      return fallback;
    const auto v = vector_of(e, attrs, key, 3);
    return {v[0], v[1], v[2]};
  }

  bool flag(const tinyxml2::XMLElement* e, const Attributes& attrs, const std::string& key,
            bool fallback) const {
    const auto it = attrs.find(key);
    if (it == attrs.end())
      return fallback;
    if (it->second == "true")
      return true;
    if (it->second == "false")
      return false;
    fail(e, "attribute '" + key + "' must be true or false, got '" + it->second + "'");
  }

  double angle(double v) const { return degrees_ ? v * kPi / 180.0 : v; }

  static Vec3 normalized(const tinyxml2::XMLElement* e, const Reader& r, Vec3 v,
                         const std::string& key) {
    const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (!(n > 1e-12))
      r.fail(e, "attribute '" + key + "' is a zero vector");
    return {v[0] / n, v[1] / n, v[2] / n};
  }

  // ---- top-level sections ----

  void read_compiler(const tinyxml2::XMLElement* e) {
    allow(e, {"angle", "inertiafromgeom", "settotalmass"});
    const Attributes a = merged(e, {});
    const std::string unit = text_or(e, "angle", "degree");
    if (unit != "degree" && unit != "radian")
      fail(e, "attribute 'angle' must be degree or radian, got '" + unit + "'");
    degrees_ = unit == "degree";
    const std::string from_geom = text_or(e, "inertiafromgeom", "auto");
    if (from_geom != "true" && from_geom != "false" && from_geom != "auto")
      fail(e, "attribute 'inertiafromgeom' must be true, false or auto");
    inertia_from_geom_ = from_geom;
    if (a.count("settotalmass")) {
      settotalmass_ = scalar(e, a, "settotalmass", 0);
      if (!(settotalmass_ > 0))
        fail(e, "attribute 'settotalmass' must be > 0");
    }
  }

  void read_option(const tinyxml2::XMLElement* e) {
    allow(e, {"timestep", "gravity", "integrator", "solver", "iterations"});
    const Attributes a = merged(e, {});
    model_.timestep = scalar(e, a, "timestep", 0.002);
    if (!(model_.timestep > 0))
      fail(e, "attribute 'timestep' must be > 0");
    model_.gravity = vec3(e, a, "gravity", {0, 0, -9.81});
    model_.integrator = text_or(e, "integrator", "Euler");
    if (model_.integrator != "Euler" && model_.integrator != "RK4")
      fail(e, "attribute 'integrator' must be Euler or RK4, got '" + model_.integrator + "'");
    for (auto* c = e->FirstChildElement(); c; c = c->NextSiblingElement()) {
      if (name_of(c) != "flag")
        fail(c, "is not supported inside <option> (only <flag contact>)");
      allow(c, {"contact"});
      const std::string v = text_or(c, "contact", "enable");
      if (v != "enable" && v != "disable")
        fail(c, "attribute 'contact' must be enable or disable");
      model_.contact = v == "enable";
    }
  }

  void read_default(const tinyxml2::XMLElement* e, DefaultClass inherited, bool top) {
    allow(e, {"class"});
    std::string cls = text_or(e, "class", top ? "main" : "");
    if (cls.empty())
      fail(e, "a nested <default> needs a class attribute");
    if (classes_.count(cls))
      fail(e, "class '" + cls + "' is defined twice");
    DefaultClass mine = inherited;
    std::vector<const tinyxml2::XMLElement*> nested;
    for (auto* c = e->FirstChildElement(); c; c = c->NextSiblingElement()) {
      const std::string n = name_of(c);
      if (n == "joint") {
        allow(c, kJointAttributes);
        mine.joint = merged(c, mine.joint);
      } else if (n == "geom") {
        allow(c, kGeomAttributes);
        mine.geom = merged(c, mine.geom);
      } else if (n == "motor") {
        allow(c, kMotorAttributes);
        mine.motor = merged(c, mine.motor);
      } else if (n == "default") {
        nested.push_back(c);
      } else {
        fail(c, "defaults for <" + n + "> are not supported (joint, geom, motor)");
      }
    }
    for (auto* key : {&mine.joint, &mine.geom, &mine.motor})
      key->erase("class");
    classes_[cls] = mine;
    for (auto* c : nested)
      read_default(c, mine, false);
  }

  const DefaultClass& class_of(const tinyxml2::XMLElement* e) const {
    const std::string cls = text_or(e, "class", "main");
    const auto it = classes_.find(cls);
    if (it == classes_.end()) {
      if (cls == "main")
        return empty_class_;
      fail(e, "unknown class '" + cls + "'");
    }
    return it->second;
  }

  // ---- the body tree ----

  void read_children(const tinyxml2::XMLElement* parent_element, int body) {
    for (auto* c = parent_element->FirstChildElement(); c; c = c->NextSiblingElement()) {
      const std::string n = name_of(c);
      if (n == "geom") {
        read_geom(c, body);
      } else if (n == "body") {
        read_body(c, body);
      } else if (n == "joint") {
        if (body == 0)
          fail(c, "a joint of the world body");
        read_joint(c, body);
      } else if (n == "inertial") {
        if (body == 0)
          fail(c, "an <inertial> of the world body");
        read_inertial(c, body);
      } else {
        fail(c, "<" + n + "> is not supported in a body (geom, joint, inertial, body)");
      }
    }
  }

  void read_body(const tinyxml2::XMLElement* e, int parent) {
    allow(e, {"name", "pos", "quat"});
    const Attributes a = merged(e, {});
    ModelBody b;
    b.name = text_or(e, "name", "");
    if (!b.name.empty() && model_.body_index(b.name) >= 0)
      fail(e, "a second body named '" + b.name + "'");
    b.parent = parent;
    b.pos = vec3(e, a, "pos", {0, 0, 0});
    if (a.count("quat")) {
      const auto q = vector_of(e, a, "quat", 4);
      b.quat = normalized_quat(e, {q[0], q[1], q[2], q[3]});
    }
    b.source = where(e);
    const int index = static_cast<int>(model_.bodies.size());
    model_.bodies.push_back(b);
    inertials_.emplace_back();
    read_children(e, index);
  }

  Quat normalized_quat(const tinyxml2::XMLElement* e, Quat q) const {
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (!(n > 1e-12))
      fail(e, "attribute 'quat' is a zero quaternion");
    return {q[0] / n, q[1] / n, q[2] / n, q[3] / n};
  }

  void read_joint(const tinyxml2::XMLElement* e, int body) {
    allow(e, kJointAttributes);
    const Attributes a = merged(e, class_of(e).joint);
    ModelJoint j;
    j.name = text_or(e, "name", "");
    if (!j.name.empty() && model_.joint_index(j.name) >= 0)
      fail(e, "a second joint named '" + j.name + "'");
    j.body = body;
    const auto type_it = a.find("type");
    const std::string type = type_it == a.end() ? "hinge" : type_it->second;
    if (type == "hinge")
      j.type = JointType::hinge;
    else if (type == "slide")
      j.type = JointType::slide;
    else if (type == "free")
      j.type = JointType::free;
    else
      fail(e, "joint type '" + type + "' is not supported (hinge, slide, free)");
    j.pos = vec3(e, a, "pos", {0, 0, 0});
    j.axis = normalized(e, *this, vec3(e, a, "axis", {0, 0, 1}), "axis");
    j.damping = scalar(e, a, "damping", 0);
    j.armature = scalar(e, a, "armature", 0);
    j.stiffness = scalar(e, a, "stiffness", 0);
    if (j.damping < 0 || j.armature < 0 || j.stiffness < 0)
      fail(e, "damping, armature and stiffness must be >= 0");
    if (scalar(e, a, "frictionloss", 0) != 0)
      fail(e, "attribute 'frictionloss' other than 0 is not supported");
    const bool angular = j.type == JointType::hinge;
    const auto unit = [&](double v) { return angular ? angle(v) : v; };
    j.springref = unit(scalar(e, a, "springref", 0));
    j.ref = unit(scalar(e, a, "ref", 0));
    // limited="auto" (MuJoCo's autolimits): limited exactly when a range is given.
    const auto lim = a.find("limited");
    bool limited = a.count("range") > 0;
    if (lim != a.end()) {
      if (lim->second != "auto")
        limited = flag(e, a, "limited", false);
    }
    if (limited) {
      if (j.type == JointType::free)
        fail(e, "a free joint cannot be limited");
      if (!a.count("range"))
        fail(e, "limited=\"true\" needs a range");
      const auto r = vector_of(e, a, "range", 2);
      if (!(r[0] < r[1]))
        fail(e, "attribute 'range' must have low < high");
      j.range = Range{unit(r[0]), unit(r[1])};
    }
    if (j.type == JointType::free && (j.damping != 0 || j.armature != 0 || j.stiffness != 0))
      fail(e, "a free joint with damping, armature or stiffness is not supported");
    j.qpos_address = model_.nq;
    j.dof_address = model_.nv;
    if (j.type == JointType::free) {
      if (body_depth(body) != 1)
        fail(e, "a free joint is supported only on a child of the world");
      if (!model_.bodies[static_cast<std::size_t>(body)].joints.empty())
        fail(e, "a free joint must be its body's only joint");
      model_.nq += 7;
      model_.nv += 6;
    } else {
      model_.nq += 1;
      model_.nv += 1;
    }
    j.source = where(e);
    const int index = static_cast<int>(model_.joints.size());
    auto& body_joints = model_.bodies[static_cast<std::size_t>(body)].joints;
    if (!body_joints.empty() &&
        model_.joints[static_cast<std::size_t>(body_joints[0])].type == JointType::free)
      fail(e, "a body with a free joint can have no other joint");
    body_joints.push_back(index);
    model_.joints.push_back(j);
  }

  int body_depth(int body) const {
    int depth = 0;
    for (int b = body; b > 0; b = model_.bodies[static_cast<std::size_t>(b)].parent)
      ++depth;
    return depth;
  }

  void read_inertial(const tinyxml2::XMLElement* e, int body) {
    allow(e, {"pos", "mass", "diaginertia"});
    const Attributes a = merged(e, {});
    for (const char* key : {"pos", "mass", "diaginertia"}) {
      if (!a.count(key))
        fail(e, std::string("attribute '") + key + "' is required");
    }
    Inertial in;
    in.present = true;
    in.pos = vec3(e, a, "pos", {0, 0, 0});
    in.mass = scalar(e, a, "mass", 0);
    in.diag = vec3(e, a, "diaginertia", {0, 0, 0});
    if (!(in.mass > 0) || in.diag[0] < 0 || in.diag[1] < 0 || in.diag[2] < 0)
      fail(e, "mass must be > 0 and diaginertia >= 0");
    in.source = where(e);
    auto& slot = inertials_[static_cast<std::size_t>(body - 1)];
    if (slot.present)
      fail(e, "a second <inertial> in one body");
    slot = in;
  }

  void read_geom(const tinyxml2::XMLElement* e, int body) {
    allow(e, kGeomAttributes);
    const Attributes a = merged(e, class_of(e).geom);
    ModelGeom g;
    g.name = text_or(e, "name", "");
    g.body = body;
    g.source = where(e);
    const auto type_it = a.find("type");
    const std::string type = type_it == a.end() ? "sphere" : type_it->second;
    if (type == "plane")
      g.type = GeomType::plane;
    else if (type == "sphere")
      g.type = GeomType::sphere;
    else if (type == "capsule")
      g.type = GeomType::capsule;
    else if (type == "box")
      g.type = GeomType::box;
    else
      fail(e, "geom type '" + type + "' is not supported (plane, sphere, capsule, box)");

    const std::vector<double> size = numbers(e, a, "size");
    const int orientations = static_cast<int>(a.count("quat")) +
                             static_cast<int>(a.count("axisangle")) +
                             static_cast<int>(a.count("fromto"));
    if (orientations > 1)
      fail(e, "give at most one of quat, axisangle and fromto");
    if (a.count("fromto")) {
      if (g.type != GeomType::capsule)
        fail(e, "fromto is supported for capsules only");
      if (a.count("pos"))
        fail(e, "fromto and pos cannot both be given");
      const auto f = vector_of(e, a, "fromto", 6);
      const Vec3 p{f[0], f[1], f[2]}, q{f[3], f[4], f[5]};
      const Vec3 d{q[0] - p[0], q[1] - p[1], q[2] - p[2]};
      const double length = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      if (!(length > 1e-12))
        fail(e, "fromto has two equal end points");
      g.pos = {(p[0] + q[0]) / 2, (p[1] + q[1]) / 2, (p[2] + q[2]) / 2};
      g.half_length = length / 2;
      g.quat = z_to(normalized(e, *this, d, "fromto"));
      if (size.empty())
        fail(e, "a capsule needs size (its radius)");
      g.radius = size[0];
    } else {
      g.pos = vec3(e, a, "pos", {0, 0, 0});
      if (a.count("quat")) {
        const auto q = vector_of(e, a, "quat", 4);
        g.quat = normalized_quat(e, {q[0], q[1], q[2], q[3]});
      } else if (a.count("axisangle")) {
        const auto v = vector_of(e, a, "axisangle", 4);
        const Vec3 axis = normalized(e, *this, {v[0], v[1], v[2]}, "axisangle");
        const double half = angle(v[3]) / 2;
        g.quat = {std::cos(half), std::sin(half) * axis[0], std::sin(half) * axis[1],
                  std::sin(half) * axis[2]};
      }
      switch (g.type) {
        case GeomType::plane:
          if (body != 0)
            fail(e, "a plane is supported only as a geom of the world");
          break;
        case GeomType::sphere:
          if (size.empty())
            fail(e, "a sphere needs size (its radius)");
          g.radius = size[0];
          break;
        case GeomType::capsule:
          if (size.size() < 2)
            fail(e, "a capsule without fromto needs size=\"radius half-length\"");
          g.radius = size[0];
          g.half_length = size[1];
          break;
        case GeomType::box:
          if (size.size() < 3)
            fail(e, "a box needs size=\"x y z\" (half extents)");
          g.half_extents = {size[0], size[1], size[2]};
          break;
      }
    }
    if (g.type != GeomType::plane) {
      if (!(g.radius > 0) && g.type != GeomType::box)
        fail(e, "the radius must be > 0");
      if (g.type == GeomType::capsule && !(g.half_length > 0))
        fail(e, "the half-length must be > 0");
      if (g.type == GeomType::box &&
          !(g.half_extents[0] > 0 && g.half_extents[1] > 0 && g.half_extents[2] > 0))
        fail(e, "the half extents must be > 0");
    }
    const auto friction = numbers(e, a, "friction");
    if (!friction.empty()) {
      if (friction.size() > 3)
        fail(e, "attribute 'friction' has at most 3 numbers");
      g.friction = friction[0];
      if (g.friction < 0)
        fail(e, "friction must be >= 0");
    }
    const auto bits = [&](const char* key) {
      const double v = scalar(e, a, key, 1);
      if (v < 0 || v != std::floor(v) || v > 2147483647.0)
        fail(e, std::string("attribute '") + key + "' must be a non-negative integer");
      return static_cast<int>(v);
    };
    g.contype = bits("contype");
    g.conaffinity = bits("conaffinity");
    g.collides = g.contype != 0 || g.conaffinity != 0;
    // Mass: the mass attribute, else density x volume.
    if (g.type != GeomType::plane) {
      if (a.count("mass")) {
        g.mass = scalar(e, a, "mass", 0);
        if (g.mass < 0)
          fail(e, "mass must be >= 0");
      } else {
        const double density = scalar(e, a, "density", 1000);
        if (density < 0)
          fail(e, "density must be >= 0");
        g.mass = density * volume(g);
      }
    }
    model_.bodies[static_cast<std::size_t>(body)].geoms.push_back(
        static_cast<int>(model_.geoms.size()));
    model_.geoms.push_back(g);
  }

  // The rotation taking the z axis onto the unit vector d (MuJoCo's frame of a fromto geom).
  static Quat z_to(const Vec3& d) {
    const double c = d[2];              // cos of the angle between z and d
    const Vec3 axis{-d[1], d[0], 0.0};  // z x d
    const double s = std::sqrt(axis[0] * axis[0] + axis[1] * axis[1]);
    if (s < 1e-12)
      return c > 0 ? Quat{1, 0, 0, 0} : Quat{0, 1, 0, 0};
    const double angle = std::atan2(s, c);
    const double h = std::sin(angle / 2) / s;
    return {std::cos(angle / 2), axis[0] * h, axis[1] * h, 0.0};
  }

  static double volume(const ModelGeom& g) {
    const double r = g.radius;
    switch (g.type) {
      case GeomType::sphere:
        return 4.0 / 3.0 * kPi * r * r * r;
      case GeomType::capsule:
        return kPi * r * r * (2 * g.half_length + 4.0 / 3.0 * r);
      case GeomType::box:
        return 8 * g.half_extents[0] * g.half_extents[1] * g.half_extents[2];
      case GeomType::plane:
        return 0;
    }
    return 0;
  }

  // Principal moments about the geom's centre, in the geom's frame.
  static Vec3 geom_inertia(const ModelGeom& g) {
    const double m = g.mass;
    const double r = g.radius;
    switch (g.type) {
      case GeomType::sphere: {
        const double i = 0.4 * m * r * r;
        return {i, i, i};
      }
      case GeomType::capsule: {
        // A cylinder of height 2h and two hemispheres, by their share of the volume.
        const double h = 2 * g.half_length;
        const double cylinder = kPi * r * r * h;
        const double sphere = 4.0 / 3.0 * kPi * r * r * r;
        const double mc = m * cylinder / (cylinder + sphere);
        const double ms = m - mc;
        double across = mc * (3 * r * r + h * h) / 12.0;
        double along = mc * r * r / 2.0;
        // Each hemisphere: about its own centre of mass (3r/8 from its flat face), moved to the
        // capsule's centre, whose distance is h/2 + 3r/8.
        const double hemi = ms / 2;
        const double own = hemi * (83.0 / 320.0) * r * r;
        const double offset = h / 2 + 3.0 * r / 8.0;
        across += 2 * (own + hemi * offset * offset);
        along += ms * 0.4 * r * r;
        return {across, across, along};
      }
      case GeomType::box: {
        const auto& e = g.half_extents;
        return {m * (e[1] * e[1] + e[2] * e[2]) / 3.0, m * (e[0] * e[0] + e[2] * e[2]) / 3.0,
                m * (e[0] * e[0] + e[1] * e[1]) / 3.0};
      }
      case GeomType::plane:
        return {0, 0, 0};
    }
    return {0, 0, 0};
  }

  // ---- actuators and tendons ----

  void read_actuators(const tinyxml2::XMLElement* section) {
    for (auto* e = section->FirstChildElement(); e; e = e->NextSiblingElement()) {
      if (name_of(e) != "motor")
        fail(e, "actuator <" + name_of(e) + "> is not supported (motor)");
      allow(e, kMotorAttributes);
      const Attributes a = merged(e, class_of(e).motor);
      ModelActuator act;
      act.name = text_or(e, "name", "");
      act.source = where(e);
      const auto joint = a.find("joint");
      if (joint == a.end())
        fail(e, "attribute 'joint' is required");
      act.joint = model_.joint_index(joint->second);
      if (act.joint < 0)
        fail(e, "unknown joint '" + joint->second + "'");
      if (model_.joints[static_cast<std::size_t>(act.joint)].type == JointType::free)
        fail(e, "a motor on a free joint is not supported");
      const auto gear = numbers(e, a, "gear");
      if (!gear.empty()) {
        act.gear = gear[0];
        for (std::size_t i = 1; i < gear.size(); ++i) {
          if (gear[i] != 0)
            fail(e, "only the first gear component is supported for a joint motor");
        }
      }
      if (!flag(e, a, "ctrllimited", a.count("ctrlrange") > 0))
        fail(e, "motors must be ctrllimited (every task has bounded actions)");
      const auto r = vector_of(e, a, "ctrlrange", 2);
      if (!(r[0] < r[1]))
        fail(e, "attribute 'ctrlrange' must have low < high");
      act.ctrlrange = {r[0], r[1]};
      model_.actuators.push_back(act);
    }
  }

  void read_tendons(const tinyxml2::XMLElement* section) {
    for (auto* e = section->FirstChildElement(); e; e = e->NextSiblingElement()) {
      if (name_of(e) != "fixed")
        fail(e, "tendon <" + name_of(e) + "> is not supported (fixed)");
      // A fixed tendon with no stiffness, damping, limits or actuator exerts no force: accept it
      // as the documentation of a coupling, refuse anything that would act.
      allow(e, {"name"});
      for (auto* j = e->FirstChildElement(); j; j = j->NextSiblingElement()) {
        if (name_of(j) != "joint")
          fail(j, "only <joint> is supported in a fixed tendon");
        allow(j, {"joint", "coef"});
        const char* joint = j->Attribute("joint");
        if (!joint || model_.joint_index(joint) < 0)
          fail(j, std::string("unknown joint '") + (joint ? joint : "") + "'");
      }
    }
  }

  // ---- masses, inertias and poses ----

  void finish_masses(const tinyxml2::XMLElement* root) {
    for (std::size_t b = 1; b < model_.bodies.size(); ++b) {
      ModelBody& body = model_.bodies[b];
      const Inertial& in = inertials_[b - 1];
      const bool use_geoms =
          inertia_from_geom_ == "true" || (inertia_from_geom_ == "auto" && !in.present);
      if (!use_geoms) {
        if (!in.present) {
          throw Error(body.source.where() + ": <body" +
                      (body.name.empty() ? "" : " name=\"" + body.name + "\"") +
                      "> has no <inertial> and inertiafromgeom is false");
        }
        body.mass = in.mass;
        body.com = in.pos;
        body.inertia = Mat3{};
        for (int k = 0; k < 3; ++k)
          body.inertia[k][k] = in.diag[k];
        continue;
      }
      double mass = 0;
      Vec3 com{0, 0, 0};
      for (int gi : body.geoms) {
        const ModelGeom& g = model_.geoms[static_cast<std::size_t>(gi)];
        mass += g.mass;
        for (int k = 0; k < 3; ++k)
          com[k] += g.mass * g.pos[k];
      }
      if (!(mass > 0)) {
        throw Error(body.source.where() + ": <body" +
                    (body.name.empty() ? "" : " name=\"" + body.name + "\"") +
                    "> has no mass (no geoms with mass)");
      }
      for (auto& c : com)
        c /= mass;
      Mat3 inertia{};
      for (int gi : body.geoms) {
        const ModelGeom& g = model_.geoms[static_cast<std::size_t>(gi)];
        const Vec3 principal = geom_inertia(g);
        const Mat3 r = quat_to_matrix(g.quat);
        const Vec3 d{g.pos[0] - com[0], g.pos[1] - com[1], g.pos[2] - com[2]};
        const double d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        for (int i = 0; i < 3; ++i) {
          for (int j = 0; j < 3; ++j) {
            double v = 0;
            for (int k = 0; k < 3; ++k)
              v += r[i][k] * principal[k] * r[j][k];
            v += g.mass * ((i == j ? d2 : 0.0) - d[i] * d[j]);
            inertia[i][j] += v;
          }
        }
      }
      body.mass = mass;
      body.com = com;
      body.inertia = inertia;
    }
    if (settotalmass_ > 0)
      model_.scale_masses(settotalmass_ / model_.total_mass());
    if (model_.bodies.size() < 2)
      fail(root, "has no bodies");
  }

  void compute_world_poses() {
    model_.qpos0.assign(static_cast<std::size_t>(model_.nq), 0.0);
    for (std::size_t b = 1; b < model_.bodies.size(); ++b) {
      ModelBody& body = model_.bodies[b];
      const ModelBody& parent = model_.bodies[static_cast<std::size_t>(body.parent)];
      const Vec3 offset = rotate(parent.world_quat, body.pos);
      body.world_pos = {parent.world_pos[0] + offset[0], parent.world_pos[1] + offset[1],
                        parent.world_pos[2] + offset[2]};
      body.world_quat = quat_multiply(parent.world_quat, body.quat);
    }
    for (const ModelJoint& j : model_.joints) {
      auto q = model_.qpos0.begin() + j.qpos_address;
      if (j.type == JointType::free) {
        const ModelBody& body = model_.bodies[static_cast<std::size_t>(j.body)];
        std::copy(body.world_pos.begin(), body.world_pos.end(), q);
        std::copy(body.world_quat.begin(), body.world_quat.end(), q + 3);
      } else {
        *q = j.ref;
      }
    }
  }

  struct Inertial {
    bool present = false;
    Vec3 pos{};
    double mass = 0;
    Vec3 diag{};
    SourceLine source;
  };

  std::string file_;
  tinyxml2::XMLDocument doc_;
  TaskModel model_;
  std::map<std::string, DefaultClass> classes_;
  DefaultClass empty_class_;
  std::vector<Inertial> inertials_;  // per body but the world
  std::vector<const tinyxml2::XMLElement*> actuator_elements_;
  std::vector<const tinyxml2::XMLElement*> tendon_elements_;
  bool degrees_ = true;  // MJCF's default angle unit
  std::string inertia_from_geom_ = "auto";
  double settotalmass_ = -1;
};

}  // namespace

TaskModel read_mjcf(std::string_view xml, const std::string& file) {
  return Reader(xml, file).read();
}

}  // namespace bcpo::envs
