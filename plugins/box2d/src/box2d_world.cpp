// The planar TaskModel as a Box2D world: bodies with the model's masses and inertias about y,
// capsules as a box between two circles, hinges as revolute joints with their limits, armature
// as geared rotors, MuJoCo's contact filter and friction rule, and the conversion between Box2D's
// state and MuJoCo's generalized coordinates.
#include "box2d_world.hpp"

#include <box2d/box2d.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "bcpo/error.hpp"

namespace bcpo::box2d {

namespace {

using envs::JointType;

constexpr double kPlanar = 1e-9;  // how far from the x-z plane a model may be

// A point or direction of the x-z plane as Box2D's x-y.
b2Vec2 flat(double x, double z) {
  return {static_cast<float>(x), static_cast<float>(z)};
}

// The pitch of a rotation about y: (cos(phi/2), 0, sin(phi/2), 0).
double pitch_of(const envs::Quat& q) {
  return 2.0 * std::atan2(q[2], q[0]);
}
bool about_y(const envs::Quat& q) {
  return std::abs(q[1]) < kPlanar && std::abs(q[3]) < kPlanar;
}

// MuJoCo's pitch rotation applied to (x, z).
std::array<double, 2> turn(double phi, double x, double z) {
  const double c = std::cos(phi), s = std::sin(phi);
  return {c * x + s * z, -s * x + c * z};
}

// What a fixture stands for (its user data is an index into Engine::fixtures, plus one).
struct FixtureInfo {
  int body = 0;
  int contype = 0, conaffinity = 0;
  double friction = 1.0;
};

}  // namespace

struct Box2dWorld::Joint {
  int model_joint = 0;
  int body = 0;
  JointType type = JointType::hinge;
  double sign = 1.0;  // hinge: Box2D joint angle = sign * (q - ref)
  bool root = false;  // one of the free body's three coordinates
  b2Joint* joint = nullptr;
};

struct Box2dWorld::Engine : b2ContactFilter, b2ContactListener {
  b2World world{b2Vec2(0.0f, -9.81f)};
  b2Body* ground = nullptr;
  std::vector<b2Body*> bodies;  // per model body; 0 is the ground
  std::vector<FixtureInfo> fixtures;
  std::vector<int> parent;

  // MuJoCo's contact rule on the bits, and never a body with its parent (a joint's two bodies
  // are excluded by Box2D already).
  bool ShouldCollide(b2Fixture* a, b2Fixture* b) override {
    const FixtureInfo& fa = fixtures[a->GetUserData().pointer - 1];
    const FixtureInfo& fb = fixtures[b->GetUserData().pointer - 1];
    if (!((fa.contype & fb.conaffinity) || (fb.contype & fa.conaffinity)))
      return false;
    if (fa.body == fb.body)
      return false;
    const auto p = [&](int body) { return body > 0 ? parent[static_cast<std::size_t>(body)] : -1; };
    if ((p(fa.body) == fb.body && fb.body != 0) || (p(fb.body) == fa.body && fa.body != 0))
      return false;
    return true;
  }
  // MuJoCo takes the larger friction of the two geoms and has no restitution.
  void PreSolve(b2Contact* contact, const b2Manifold*) override {
    const FixtureInfo& fa = fixtures[contact->GetFixtureA()->GetUserData().pointer - 1];
    const FixtureInfo& fb = fixtures[contact->GetFixtureB()->GetUserData().pointer - 1];
    contact->SetFriction(static_cast<float>(std::max(fa.friction, fb.friction)));
    contact->SetRestitution(0.0f);
  }
};

Box2dWorld::Box2dWorld(const envs::TaskModel& model, const WorldOptions& options)
    : model_(model), options_(options) {
  if (options_.velocity_iterations < 1 || options_.position_iterations < 1)
    throw Error("box2d: velocity_iterations and position_iterations must be >= 1");
  build();
  actuator_forces_.assign(static_cast<std::size_t>(model_.nv), 0.0);
}

Box2dWorld::~Box2dWorld() = default;

void Box2dWorld::build() {
  const envs::TaskModel& m = model_;
  const std::string where = "box2d: " + m.file + ": ";
  engine_.reset();
  engine_ = std::make_unique<Engine>();
  Engine& e = *engine_;
  b2World& world = e.world;
  if (std::abs(m.gravity[1]) > kPlanar)
    throw Error(where + "gravity out of the x-z plane");
  world.SetGravity(flat(m.gravity[0], m.gravity[2]));
  world.SetAllowSleeping(false);
  world.SetContactFilter(&e);
  world.SetContactListener(&e);

  b2BodyDef ground_def;
  e.ground = world.CreateBody(&ground_def);
  e.bodies.assign(m.bodies.size(), nullptr);
  e.bodies[0] = e.ground;
  e.parent.assign(m.bodies.size(), -1);
  joints_.clear();
  rotors_.clear();

  const auto add_fixture = [&](b2Body* body, b2Shape& shape, const envs::ModelGeom& g) {
    e.fixtures.push_back({g.body, g.contype, g.conaffinity, g.friction});
    b2FixtureDef def;
    def.shape = &shape;
    def.density = 0.0f;  // the model's mass data are set on the body
    def.friction = static_cast<float>(g.friction);
    def.restitution = 0.0f;
    def.userData.pointer = e.fixtures.size();
    body->CreateFixture(&def);
  };
  const auto add_geom = [&](b2Body* body, const envs::ModelGeom& g) {
    if (!m.contact || !g.collides)
      return;
    if (std::abs(g.pos[1]) > kPlanar)
      throw Error(where + g.source.where() + ": a geom out of the x-z plane");
    const b2Vec2 centre = flat(g.pos[0], g.pos[2]);
    switch (g.type) {
      case envs::GeomType::plane: {
        const envs::Mat3 r = envs::quat_to_matrix(g.quat);
        if (std::abs(r[2][2] - 1.0) > kPlanar)
          throw Error(where + g.source.where() + ": only a horizontal floor plane is supported");
        b2EdgeShape edge;  // the floor, far beyond any episode's reach
        edge.SetTwoSided(flat(-1e4, g.pos[2]), flat(1e4, g.pos[2]));
        add_fixture(body, edge, g);
        break;
      }
      case envs::GeomType::sphere: {
        b2CircleShape circle;
        circle.m_p = centre;
        circle.m_radius = static_cast<float>(g.radius);
        add_fixture(body, circle, g);
        break;
      }
      case envs::GeomType::capsule: {
        // A box between two circles: the capsule's exact outline. Box2D keeps a skin of
        // b2_polygonRadius around polygons, so the box is that much thinner than the radius.
        const envs::Mat3 r = envs::quat_to_matrix(g.quat);
        if (std::abs(r[1][2]) > kPlanar)
          throw Error(where + g.source.where() + ": a capsule out of the x-z plane");
        const double ax = r[0][2], az = r[2][2];
        for (double end : {-1.0, 1.0}) {
          b2CircleShape circle;
          circle.m_p =
              flat(g.pos[0] + end * g.half_length * ax, g.pos[2] + end * g.half_length * az);
          circle.m_radius = static_cast<float>(g.radius);
          add_fixture(body, circle, g);
        }
        const double thickness = g.radius - b2_polygonRadius;
        if (thickness > 0.001) {
          b2PolygonShape box;
          box.SetAsBox(static_cast<float>(g.half_length), static_cast<float>(thickness), centre,
                       static_cast<float>(std::atan2(az, ax)));
          add_fixture(body, box, g);
        }
        break;
      }
      case envs::GeomType::box: {
        if (!about_y(g.quat))
          throw Error(where + g.source.where() + ": a box turned out of the x-z plane");
        b2PolygonShape box;
        box.SetAsBox(static_cast<float>(std::max(0.001, g.half_extents[0] - b2_polygonRadius)),
                     static_cast<float>(std::max(0.001, g.half_extents[2] - b2_polygonRadius)),
                     centre, static_cast<float>(-pitch_of(g.quat)));
        add_fixture(body, box, g);
        break;
      }
    }
  };
  for (const auto& g : m.geoms) {
    if (g.body == 0)
      add_geom(e.ground, g);
  }

  for (std::size_t b = 1; b < m.bodies.size(); ++b) {
    const envs::ModelBody& body = m.bodies[b];
    e.parent[b] = body.parent;
    if (!about_y(body.world_quat) || std::abs(body.world_pos[1]) > kPlanar) {
      throw Error(where + body.source.where() + ": body '" + body.name +
                  "' is not in the x-z plane: box2d simulates planar tasks only");
    }
    b2BodyDef def;
    def.type = b2_dynamicBody;
    def.position = flat(body.world_pos[0], body.world_pos[2]);
    def.angle = static_cast<float>(-pitch_of(body.world_quat));
    def.fixedRotation = false;
    b2Body* bb = world.CreateBody(&def);
    e.bodies[b] = bb;
    for (int gi : body.geoms)
      add_geom(bb, m.geoms[static_cast<std::size_t>(gi)]);
    if (std::abs(body.com[1]) > kPlanar)
      throw Error(where + body.source.where() + ": a centre of mass out of the x-z plane");
    b2MassData mass;
    mass.mass = static_cast<float>(body.mass);
    mass.center = flat(body.com[0], body.com[2]);
    // Box2D wants the inertia about the body's origin.
    mass.I = static_cast<float>(
        body.inertia[1][1] + body.mass * (body.com[0] * body.com[0] + body.com[2] * body.com[2]));
    bb->SetMassData(&mass);

    // Its joints: the planar root (slide x, slide z, hinge y), CartPole's slider, or one hinge.
    const auto& ids = body.joints;
    const auto joint = [&](std::size_t k) -> const envs::ModelJoint& {
      return m.joints[static_cast<std::size_t>(ids[k])];
    };
    const auto axis_is = [](const envs::ModelJoint& j, int k) {
      return std::abs(std::abs(j.axis[static_cast<std::size_t>(k)]) - 1.0) < kPlanar;
    };
    const bool root = body.parent == 0 && ids.size() == 3 && joint(0).type == JointType::slide &&
                      axis_is(joint(0), 0) && joint(1).type == JointType::slide &&
                      axis_is(joint(1), 2) && joint(2).type == JointType::hinge &&
                      axis_is(joint(2), 1);
    if (root) {
      root_body_ = static_cast<int>(b);
      for (std::size_t k = 0; k < 3; ++k) {
        const auto& j = joint(k);
        if (j.damping != 0 || j.stiffness != 0 || j.armature != 0 || j.range)
          throw Error(where + j.source.where() +
                      ": a root joint with damping, stiffness, "
                      "armature or a range is not supported");
        const double p = std::sqrt(j.pos[0] * j.pos[0] + j.pos[1] * j.pos[1] + j.pos[2] * j.pos[2]);
        if (k == 2 && p > kPlanar)
          throw Error(where + j.source.where() + ": the root hinge must sit at the body's origin");
        root_joints_[k] = ids[k];
        Joint rj;
        rj.model_joint = ids[k];
        rj.body = static_cast<int>(b);
        rj.type = j.type;
        rj.root = true;
        rj.sign = k == 2 ? -j.axis[1] : (k == 0 ? j.axis[0] : j.axis[2]);
        joints_.push_back(rj);
      }
      continue;
    }
    if (ids.size() != 1) {
      throw Error(where + body.source.where() + ": body '" + body.name + "' has " +
                  std::to_string(ids.size()) +
                  " joints; box2d supports one hinge per body "
                  "below the planar root");
    }
    const auto& j = joint(0);
    const auto anchor0 = envs::rotate(body.world_quat, j.pos);
    const b2Vec2 anchor = flat(body.world_pos[0] + anchor0[0], body.world_pos[2] + anchor0[2]);
    Joint mj;
    mj.model_joint = ids[0];
    mj.body = static_cast<int>(b);
    mj.type = j.type;
    b2Body* parent = e.bodies[static_cast<std::size_t>(body.parent)];
    if (j.type == JointType::hinge) {
      if (!axis_is(j, 1))
        throw Error(where + j.source.where() +
                    ": a hinge whose axis is not y (the plane's normal)");
      mj.sign = -j.axis[1];
      b2RevoluteJointDef def;
      def.Initialize(parent, bb, anchor);
      def.collideConnected = false;
      if (j.range) {
        const double a = mj.sign * (j.range->low - j.ref), c = mj.sign * (j.range->high - j.ref);
        def.enableLimit = true;
        def.lowerAngle = static_cast<float>(std::min(a, c));
        def.upperAngle = static_cast<float>(std::max(a, c));
      }
      mj.joint = world.CreateJoint(&def);
    } else if (j.type == JointType::slide && body.parent == 0 && std::abs(j.axis[1]) < kPlanar) {
      b2PrismaticJointDef def;
      def.Initialize(parent, bb, anchor, flat(j.axis[0], j.axis[2]));
      def.collideConnected = false;
      if (j.range) {
        def.enableLimit = true;
        def.lowerTranslation = static_cast<float>(j.range->low - j.ref);
        def.upperTranslation = static_cast<float>(j.range->high - j.ref);
      }
      mj.joint = world.CreateJoint(&def);
    } else {
      throw Error(where + j.source.where() + ": joint '" + j.name +
                  "' is not supported by box2d (hinges about y, and a slide in the plane from "
                  "the world)");
    }
    if (j.armature != 0) {
      if (j.type != JointType::hinge)
        throw Error(where + j.source.where() + ": armature on a slide joint is not supported");
      // A rotor of inertia A pinned to the ground, geared 1:1 to the joint's angle: its kinetic
      // energy is MuJoCo's armature term A qdot^2 / 2 and it pushes on nothing else.
      b2BodyDef rotor_def;
      rotor_def.type = b2_dynamicBody;
      rotor_def.position = anchor;
      b2Body* rotor = world.CreateBody(&rotor_def);
      b2MassData rotor_mass;
      rotor_mass.mass = 1.0f;  // pinned: its mass moves nothing
      rotor_mass.center = b2Vec2(0.0f, 0.0f);
      rotor_mass.I = static_cast<float>(j.armature);
      rotor->SetMassData(&rotor_mass);
      b2RevoluteJointDef pin;
      pin.Initialize(e.ground, rotor, anchor);
      b2Joint* pin_joint = world.CreateJoint(&pin);
      b2GearJointDef gear;
      gear.bodyA = rotor;
      gear.bodyB = bb;
      gear.joint1 = pin_joint;
      gear.joint2 = mj.joint;
      gear.ratio = -1.0f;  // rotor angle - joint angle = 0
      world.CreateJoint(&gear);
      rotors_.push_back({rotor, static_cast<int>(joints_.size())});
    }
    joints_.push_back(mj);
  }
  if (root_body_ < 0 && m.body_index("cart") < 0)
    throw Error(where + "no planar root (slide x, slide z, hinge y) and no cart");
}

double Box2dWorld::joint_position(const Joint& j) const {
  const auto& mj = model_.joints[static_cast<std::size_t>(j.model_joint)];
  if (j.type == JointType::hinge)
    return mj.ref + static_cast<const b2RevoluteJoint*>(j.joint)->GetJointAngle() * j.sign;
  return mj.ref + static_cast<const b2PrismaticJoint*>(j.joint)->GetJointTranslation();
}

double Box2dWorld::joint_speed(const Joint& j) const {
  if (j.type == JointType::hinge)
    return static_cast<const b2RevoluteJoint*>(j.joint)->GetJointSpeed() * j.sign;
  return static_cast<const b2PrismaticJoint*>(j.joint)->GetJointSpeed();
}

void Box2dWorld::set_state(std::span<const double> qpos, std::span<const double> qvel) {
  const envs::TaskModel& m = model_;
  if (qpos.size() != static_cast<std::size_t>(m.nq) ||
      qvel.size() != static_cast<std::size_t>(m.nv)) {
    throw Error("box2d: set_state needs " + std::to_string(m.nq) + " qpos and " +
                std::to_string(m.nv) + " qvel values");
  }
  build();  // forget every contact and joint impulse Box2D caches for warm starting
  // Forward kinematics in the plane: per body its origin (x, z), pitch, origin velocity and
  // pitch rate, parents first.
  const std::size_t n = m.bodies.size();
  std::vector<std::array<double, 2>> origin(n), velocity(n);
  std::vector<double> pitch(n, 0.0), rate(n, 0.0);
  std::vector<const Joint*> joint_of(n, nullptr);
  for (const Joint& j : joints_) {
    if (!j.root)
      joint_of[static_cast<std::size_t>(j.body)] = &j;
  }
  for (std::size_t b = 1; b < n; ++b) {
    const auto& body = m.bodies[b];
    const auto& mj0 = m.joints[static_cast<std::size_t>(body.joints[0])];
    if (static_cast<int>(b) == root_body_) {
      const auto& jx = m.joints[static_cast<std::size_t>(root_joints_[0])];
      const auto& jz = m.joints[static_cast<std::size_t>(root_joints_[1])];
      const auto& jy = m.joints[static_cast<std::size_t>(root_joints_[2])];
      const auto qx = static_cast<std::size_t>(jx.qpos_address);
      const auto qz = static_cast<std::size_t>(jz.qpos_address);
      const auto qy = static_cast<std::size_t>(jy.qpos_address);
      origin[b] = {body.world_pos[0] + jx.axis[0] * (qpos[qx] - jx.ref),
                   body.world_pos[2] + jz.axis[2] * (qpos[qz] - jz.ref)};
      pitch[b] = pitch_of(body.world_quat) + jy.axis[1] * (qpos[qy] - jy.ref);
      velocity[b] = {jx.axis[0] * qvel[static_cast<std::size_t>(jx.dof_address)],
                     jz.axis[2] * qvel[static_cast<std::size_t>(jz.dof_address)]};
      rate[b] = jy.axis[1] * qvel[static_cast<std::size_t>(jy.dof_address)];
      continue;
    }
    const std::size_t p = static_cast<std::size_t>(body.parent);
    const auto& parent = m.bodies[p];
    const double parent_pitch0 = p == 0 ? 0.0 : pitch_of(parent.world_quat);
    const double pitch0 = pitch_of(body.world_quat);
    const double q = qpos[static_cast<std::size_t>(mj0.qpos_address)];
    const double qd = qvel[static_cast<std::size_t>(mj0.dof_address)];
    const auto anchor_rel = envs::rotate(body.world_quat, mj0.pos);
    const std::array<double, 2> anchor0{body.world_pos[0] + anchor_rel[0],
                                        body.world_pos[2] + anchor_rel[2]};
    const std::array<double, 2> parent_origin0{parent.world_pos[0], parent.world_pos[2]};
    // The anchor is fixed in the parent; the body turns about it.
    const auto in_parent =
        turn(-parent_pitch0, anchor0[0] - parent_origin0[0], anchor0[1] - parent_origin0[1]);
    const auto anchor_now = turn(pitch[p], in_parent[0], in_parent[1]);
    const std::array<double, 2> anchor{origin[p][0] + anchor_now[0], origin[p][1] + anchor_now[1]};
    double joint_turn = 0.0, joint_rate = 0.0;
    std::array<double, 2> slide{0.0, 0.0}, slide_rate{0.0, 0.0};
    if (mj0.type == JointType::hinge) {
      joint_turn = mj0.axis[1] * (q - mj0.ref);
      joint_rate = mj0.axis[1] * qd;
    } else {
      slide = {mj0.axis[0] * (q - mj0.ref), mj0.axis[2] * (q - mj0.ref)};
      slide_rate = {mj0.axis[0] * qd, mj0.axis[2] * qd};
    }
    pitch[b] = pitch[p] + (pitch0 - parent_pitch0) + joint_turn;
    rate[b] = rate[p] + joint_rate;
    const auto from_anchor0 =
        turn(-pitch0, body.world_pos[0] - anchor0[0], body.world_pos[2] - anchor0[1]);
    const auto from_anchor = turn(pitch[b], from_anchor0[0], from_anchor0[1]);
    origin[b] = {anchor[0] + from_anchor[0] + slide[0], anchor[1] + from_anchor[1] + slide[1]};
    // v_anchor = v_parent + w_p x (anchor - o_p); v = v_anchor + w x (o - anchor) (+ slide).
    const auto cross = [](double w, double x, double z) {
      return std::array<double, 2>{w * z, -w * x};
    };
    const auto va = cross(rate[p], anchor[0] - origin[p][0], anchor[1] - origin[p][1]);
    const auto vb = cross(rate[b], origin[b][0] - anchor[0], origin[b][1] - anchor[1]);
    velocity[b] = {velocity[p][0] + va[0] + vb[0] + slide_rate[0],
                   velocity[p][1] + va[1] + vb[1] + slide_rate[1]};
  }
  for (std::size_t b = 1; b < n; ++b) {
    b2Body* bb = engine_->bodies[b];
    bb->SetTransform(flat(origin[b][0], origin[b][1]), static_cast<float>(-pitch[b]));
    const b2Vec2 com = bb->GetWorldCenter();
    const double cx = com.x - origin[b][0], cz = com.y - origin[b][1];
    // v_com = v_origin + w x (com - origin), with w about y: (w z, -w x).
    bb->SetLinearVelocity(flat(velocity[b][0] + rate[b] * cz, velocity[b][1] - rate[b] * cx));
    bb->SetAngularVelocity(static_cast<float>(-rate[b]));
  }
  for (const auto& [rotor, index] : rotors_) {
    const Joint& j = joints_[static_cast<std::size_t>(index)];
    const auto& mj = m.joints[static_cast<std::size_t>(j.model_joint)];
    const double q = qpos[static_cast<std::size_t>(mj.qpos_address)];
    const double qd = qvel[static_cast<std::size_t>(mj.dof_address)];
    rotor->SetTransform(rotor->GetPosition(), static_cast<float>(j.sign * (q - mj.ref)));
    rotor->SetAngularVelocity(static_cast<float>(j.sign * qd));
  }
  std::fill(actuator_forces_.begin(), actuator_forces_.end(), 0.0);
}

void Box2dWorld::get_state(std::span<double> qpos, std::span<double> qvel) const {
  const envs::TaskModel& m = model_;
  for (const Joint& j : joints_) {
    const auto& mj = m.joints[static_cast<std::size_t>(j.model_joint)];
    const auto qa = static_cast<std::size_t>(mj.qpos_address);
    const auto va = static_cast<std::size_t>(mj.dof_address);
    if (!j.root) {
      qpos[qa] = joint_position(j);
      qvel[va] = joint_speed(j);
      continue;
    }
    const b2Body* body = engine_->bodies[static_cast<std::size_t>(j.body)];
    const auto& mb = m.bodies[static_cast<std::size_t>(j.body)];
    const b2Vec2 o = body->GetPosition();
    const b2Vec2 v = body->GetLinearVelocityFromWorldPoint(o);
    if (mj.type == JointType::hinge) {
      // pitch = pitch0 + axis_y (q - ref); Box2D's angle is -pitch.
      qpos[qa] =
          mj.ref + mj.axis[1] * (-static_cast<double>(body->GetAngle()) - pitch_of(mb.world_quat));
      qvel[va] = mj.axis[1] * -static_cast<double>(body->GetAngularVelocity());
    } else if (std::abs(mj.axis[0]) > 0.5) {
      qpos[qa] = mj.ref + mj.axis[0] * (o.x - mb.world_pos[0]);
      qvel[va] = mj.axis[0] * v.x;
    } else {
      qpos[qa] = mj.ref + mj.axis[2] * (o.y - mb.world_pos[2]);
      qvel[va] = mj.axis[2] * v.y;
    }
  }
}

void Box2dWorld::step(std::span<const double> ctrl) {
  const envs::TaskModel& m = model_;
  std::fill(actuator_forces_.begin(), actuator_forces_.end(), 0.0);
  for (std::size_t a = 0; a < m.actuators.size(); ++a) {
    const auto& act = m.actuators[a];
    const auto& mj = m.joints[static_cast<std::size_t>(act.joint)];
    actuator_forces_[static_cast<std::size_t>(mj.dof_address)] += act.gear * ctrl[a];
  }
  for (const Joint& j : joints_) {
    if (j.root)
      continue;
    const auto& mj = m.joints[static_cast<std::size_t>(j.model_joint)];
    // The generalized force on q: the motors' and MuJoCo's passive spring and damper.
    const double q = joint_position(j);
    const double force = actuator_forces_[static_cast<std::size_t>(mj.dof_address)] -
                         mj.damping * joint_speed(j) - mj.stiffness * (q - mj.springref);
    if (force == 0.0)
      continue;
    b2Body* child = j.joint->GetBodyB();
    b2Body* parent = j.joint->GetBodyA();
    if (j.type == JointType::hinge) {
      // Box2D's angle moves by sign per unit of q: a torque sign * force on the child.
      const float torque = static_cast<float>(j.sign * force);
      child->ApplyTorque(torque, true);
      parent->ApplyTorque(-torque, true);
    } else {
      const b2Vec2 axis = flat(mj.axis[0] * force, mj.axis[2] * force);
      child->ApplyForceToCenter(axis, true);
      parent->ApplyForceToCenter(-axis, true);
    }
  }
  engine_->world.Step(static_cast<float>(m.timestep), options_.velocity_iterations,
                      options_.position_iterations);
}

envs::BodyPose Box2dWorld::body_pose(int body) const {
  envs::BodyPose pose;
  pose.rotation = envs::quat_to_matrix({1, 0, 0, 0});
  if (body <= 0)
    return pose;
  const b2Body* b = engine_->bodies[static_cast<std::size_t>(body)];
  const double phi = -static_cast<double>(b->GetAngle());
  pose.origin = {b->GetPosition().x, 0.0, b->GetPosition().y};
  pose.rotation = envs::quat_to_matrix({std::cos(phi / 2), 0.0, std::sin(phi / 2), 0.0});
  pose.com = {b->GetWorldCenter().x, 0.0, b->GetWorldCenter().y};
  pose.angular = {0.0, -static_cast<double>(b->GetAngularVelocity()), 0.0};
  pose.com_velocity = {b->GetLinearVelocity().x, 0.0, b->GetLinearVelocity().y};
  return pose;
}

std::array<envs::Vec3, 2> Box2dWorld::contact_wrench(int) const {
  return {envs::Vec3{0, 0, 0}, envs::Vec3{0, 0, 0}};
}

double Box2dWorld::body_mass(int body) const {
  return engine_->bodies[static_cast<std::size_t>(body)]->GetMass();
}

double Box2dWorld::body_inertia(int body) const {
  // GetInertia is about the origin.
  const b2Body* b = engine_->bodies[static_cast<std::size_t>(body)];
  const b2Vec2 c = b->GetLocalCenter();
  return b->GetInertia() - b->GetMass() * (c.x * c.x + c.y * c.y);
}

double Box2dWorld::total_mass() const {
  double mass = 0;
  for (std::size_t b = 1; b < engine_->bodies.size(); ++b)
    mass += engine_->bodies[b]->GetMass();
  return mass;
}

}  // namespace bcpo::box2d
