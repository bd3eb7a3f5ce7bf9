// The TaskModel as a btMultiBody world: frames, joints, limits, colliders with MuJoCo's contact
// filter, and the conversion between Bullet's state and MuJoCo's generalized coordinates.
#include "bullet_world.hpp"

#include <btBulletDynamicsCommon.h>

#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyGearConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <string>

#include "bcpo/error.hpp"

namespace bcpo::bullet {

namespace {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using envs::JointType;

Vector3d to_eigen(const envs::Vec3& v) {
  return {v[0], v[1], v[2]};
}
Matrix3d to_eigen(const envs::Mat3& m) {
  Matrix3d r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      r(i, j) = m[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
  return r;
}
envs::Vec3 to_array(const Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}
envs::Mat3 to_array(const Matrix3d& m) {
  envs::Mat3 r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      r[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] = m(i, j);
  return r;
}
Quaterniond to_eigen_quat(const envs::Quat& q) {
  return Quaterniond(q[0], q[1], q[2], q[3]).normalized();
}
btVector3 to_bt(const Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}
Vector3d from_bt(const btVector3& v) {
  return {v.x(), v.y(), v.z()};
}
btQuaternion to_bt(const Quaterniond& q) {
  return {q.x(), q.y(), q.z(), q.w()};  // Bullet's order is x, y, z, w
}
Quaterniond from_bt(const btQuaternion& q) {
  return Quaterniond(q.w(), q.x(), q.y(), q.z());
}

// Principal axes of a symmetric inertia: a proper rotation V with V^T I V diagonal, and the
// diagonal (clamped at 0 against rounding).
struct Principal {
  Matrix3d axes = Matrix3d::Identity();
  Vector3d moments = Vector3d::Zero();
};
Principal principal_axes(const Matrix3d& inertia) {
  Principal p;
  if (inertia.cwiseAbs().maxCoeff() == 0.0)
    return p;
  const Eigen::SelfAdjointEigenSolver<Matrix3d> solver(inertia);
  p.axes = solver.eigenvectors();
  if (p.axes.determinant() < 0)
    p.axes.col(2) *= -1.0;
  p.moments = solver.eigenvalues().cwiseMax(0.0);
  return p;
}

// MuJoCo's contact rule: two geoms may touch when (contype_a & conaffinity_b) or
// (contype_b & conaffinity_a), never within one weld group (bodies fixed to each other) and, by
// MuJoCo's filterparent default, never between a body and its parent unless the parent is the
// world. Each collision object carries its body (user index) and its bits (user indices 2, 3).
struct MujocoPairFilter final : btOverlapFilterCallback {
  std::vector<int> weld;         // per body: the body its weld group hangs from
  std::vector<int> weld_parent;  // per body: the weld group of its weld root's parent (-1 world)

  bool needBroadphaseCollision(btBroadphaseProxy* p0, btBroadphaseProxy* p1) const override {
    const auto* a = static_cast<const btCollisionObject*>(p0->m_clientObject);
    const auto* b = static_cast<const btCollisionObject*>(p1->m_clientObject);
    if (!a || !b)
      return false;
    const bool bits = (a->getUserIndex2() & b->getUserIndex3()) != 0 ||
                      (b->getUserIndex2() & a->getUserIndex3()) != 0;
    if (!bits)
      return false;
    const int wa = weld[static_cast<std::size_t>(a->getUserIndex())];
    const int wb = weld[static_cast<std::size_t>(b->getUserIndex())];
    if (wa == wb)
      return false;
    const int pa = weld_parent[static_cast<std::size_t>(wa)];
    const int pb = weld_parent[static_cast<std::size_t>(wb)];
    if ((pa == wb && wb != 0) || (pb == wa && wa != 0))
      return false;
    return true;
  }
};

}  // namespace

// One Bullet link, or the base (index 0 of links_).
struct BulletWorld::Link {
  int body = 0;
  int joint = -1;                             // model joint, -1 for a fixed link or a fixed base
  Matrix3d rotation0 = Matrix3d::Identity();  // link frame in the world at qpos0
  Vector3d origin0 = Vector3d::Zero();
  // After the last set_state or step (world frame).
  Matrix3d rotation = Matrix3d::Identity();
  Vector3d origin = Vector3d::Zero();
  Vector3d angular = Vector3d::Zero();
  Vector3d linear = Vector3d::Zero();
  btCollisionObject* collider = nullptr;
};

struct BulletWorld::Engine {
  btDefaultCollisionConfiguration collision_configuration;
  btCollisionDispatcher dispatcher{&collision_configuration};
  btDbvtBroadphase broadphase;
  btMultiBodyConstraintSolver solver;
  std::unique_ptr<btMultiBodyDynamicsWorld> world;
  std::unique_ptr<btMultiBody> body;
  std::unique_ptr<btMultiBody> rotors;  // one world-fixed rotor per hinge with armature
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btCollisionObject>> objects;  // link colliders and static geoms
  std::vector<std::unique_ptr<btMultiBodyConstraint>> constraints;
  MujocoPairFilter filter;
  // forwardKinematics scratch (no allocation per step once sized).
  btAlignedObjectArray<btQuaternion> world_to_local;
  btAlignedObjectArray<btVector3> local_origin;
  std::vector<btVector3> omega, velocity;

  Engine() {
    world = std::make_unique<btMultiBodyDynamicsWorld>(&dispatcher, &broadphase, &solver,
                                                       &collision_configuration);
  }
  ~Engine() {
    // Everything leaves the world before it is destroyed.
    for (auto& c : constraints)
      world->removeMultiBodyConstraint(c.get());
    for (auto& o : objects)
      world->removeCollisionObject(o.get());
    if (body)
      world->removeMultiBody(body.get());
    if (rotors)
      world->removeMultiBody(rotors.get());
    world.reset();
  }
};

BulletWorld::BulletWorld(const envs::TaskModel& model, const WorldOptions& options)
    : model_(model), engine_(std::make_unique<Engine>()) {
  build(options);
}

BulletWorld::~BulletWorld() = default;

void BulletWorld::build(const WorldOptions& options) {
  const envs::TaskModel& m = model_;
  const std::string where = "bullet: " + m.file + ": ";
  const std::size_t nbody = m.bodies.size();

  // The base: the free-jointed body, or a fixed base at the world origin.
  for (const auto& j : m.joints) {
    if (j.type == JointType::free) {
      floating_base_ = true;
      base_body_ = j.body;
    }
  }
  for (std::size_t b = 1; b < nbody; ++b) {
    if (floating_base_ && m.bodies[b].parent == 0 && static_cast<int>(b) != base_body_) {
      throw Error(where + "body '" + m.bodies[b].name +
                  "' hangs from the world beside the free-jointed body: one tree only");
    }
  }
  for (const auto& j : m.joints) {
    if (j.type == JointType::slide && j.armature != 0)
      throw Error(where + "joint '" + j.name + "': armature on a slide joint is not supported");
  }

  // World poses of the bodies at qpos0.
  std::vector<Matrix3d> body_rotation(nbody);
  std::vector<Vector3d> body_origin(nbody);
  for (std::size_t b = 0; b < nbody; ++b) {
    body_rotation[b] = to_eigen_quat(m.bodies[b].world_quat).toRotationMatrix();
    body_origin[b] = to_eigen(m.bodies[b].world_pos);
  }
  body_principal_.assign(nbody, envs::Mat3{});
  body_last_link_.assign(nbody, 0);
  joint_link_.assign(m.joints.size(), 0);

  // Plan the links (parents before children, as the model lists its bodies).
  struct Plan {
    Link link;
    double mass = 0;
    Vector3d moments = Vector3d::Zero();
    int parent = 0;                     // index into links_
    Vector3d pivot = Vector3d::Zero();  // world, at qpos0
  };
  std::vector<Plan> plans;
  {
    Plan base;
    base.link.body = floating_base_ ? base_body_ : 0;
    if (floating_base_) {
      const auto& body = m.bodies[static_cast<std::size_t>(base_body_)];
      const Principal p = principal_axes(to_eigen(body.inertia));
      base.mass = body.mass;
      base.moments = p.moments;
      base.link.rotation0 = body_rotation[static_cast<std::size_t>(base_body_)] * p.axes;
      base.link.origin0 = body_origin[static_cast<std::size_t>(base_body_)] +
                          body_rotation[static_cast<std::size_t>(base_body_)] * to_eigen(body.com);
      body_principal_[static_cast<std::size_t>(base_body_)] = to_array(p.axes);
      joint_link_[static_cast<std::size_t>(body.joints[0])] = 0;
    }
    plans.push_back(base);
  }
  for (std::size_t b = 1; b < nbody; ++b) {
    if (floating_base_ && static_cast<int>(b) == base_body_)
      continue;
    const auto& body = m.bodies[b];
    int parent_link = body_last_link_[static_cast<std::size_t>(body.parent)];
    const std::size_t n = std::max<std::size_t>(1, body.joints.size());
    for (std::size_t k = 0; k < n; ++k) {
      const bool last = k + 1 == n;
      const int joint = body.joints.empty() ? -1 : body.joints[k];
      Plan plan;
      plan.link.body = static_cast<int>(b);
      plan.link.joint = joint;
      plan.parent = parent_link;
      // A massless joint link has no inertia: armature is a geared rotor (below).
      const Principal p = principal_axes(last ? to_eigen(body.inertia) : Matrix3d::Zero());
      plan.moments = p.moments;
      plan.link.rotation0 = body_rotation[b] * p.axes;
      if (last) {
        plan.mass = body.mass;
        plan.link.origin0 = body_origin[b] + body_rotation[b] * to_eigen(body.com);
        body_principal_[b] = to_array(p.axes);
      } else {
        plan.link.origin0 = body_origin[b];  // massless: its centre is the body's origin
      }
      plan.pivot =
          joint >= 0
              ? Vector3d(body_origin[b] +
                         body_rotation[b] * to_eigen(m.joints[static_cast<std::size_t>(joint)].pos))
              : body_origin[b];
      const int index = static_cast<int>(plans.size());
      if (joint >= 0)
        joint_link_[static_cast<std::size_t>(joint)] = index;
      if (last)
        body_last_link_[b] = index;
      plans.push_back(plan);
      parent_link = index;
    }
  }

  // The multibody.
  const int nlinks = static_cast<int>(plans.size()) - 1;
  auto& e = *engine_;
  e.body = std::make_unique<btMultiBody>(nlinks, plans[0].mass, to_bt(plans[0].moments),
                                         !floating_base_, false);
  btMultiBody& mb = *e.body;
  mb.setBasePos(to_bt(plans[0].link.origin0));
  mb.setWorldToBaseRot(to_bt(Quaterniond(plans[0].link.rotation0).conjugate()));
  for (int i = 1; i <= nlinks; ++i) {
    const Plan& p = plans[static_cast<std::size_t>(i)];
    const Link& parent = plans[static_cast<std::size_t>(p.parent)].link;
    const Matrix3d& r = p.link.rotation0;
    const btQuaternion rot_parent_to_this =
        to_bt(Quaterniond(Matrix3d(r.transpose() * parent.rotation0)).normalized());
    const btVector3 parent_to_pivot =
        to_bt(parent.rotation0.transpose() * (p.pivot - parent.origin0));
    const btVector3 pivot_to_com = to_bt(r.transpose() * (p.link.origin0 - p.pivot));
    const int bt_parent = p.parent - 1;  // Bullet: -1 is the base
    if (p.link.joint < 0) {
      mb.setupFixed(i - 1, p.mass, to_bt(p.moments), bt_parent, rot_parent_to_this, parent_to_pivot,
                    pivot_to_com);
      continue;
    }
    const auto& j = m.joints[static_cast<std::size_t>(p.link.joint)];
    const btVector3 axis =
        to_bt(r.transpose() * body_rotation[static_cast<std::size_t>(j.body)] * to_eigen(j.axis));
    if (j.type == JointType::hinge) {
      mb.setupRevolute(i - 1, p.mass, to_bt(p.moments), bt_parent, rot_parent_to_this, axis,
                       parent_to_pivot, pivot_to_com, true);
    } else {
      mb.setupPrismatic(i - 1, p.mass, to_bt(p.moments), bt_parent, rot_parent_to_this, axis,
                        parent_to_pivot, pivot_to_com, true);
    }
  }
  mb.finalizeMultiDof();
  // MuJoCo has none of Bullet's defaults: no velocity damping, no velocity or impulse caps.
  mb.setLinearDamping(0);
  mb.setAngularDamping(0);
  mb.setMaxCoordinateVelocity(1e6);
  mb.setMaxAppliedImpulse(1e6);
  mb.setUseGyroTerm(true);
  mb.setCanSleep(false);
  mb.setHasSelfCollision(true);  // the pair filter decides, as MuJoCo's contact rule

  btMultiBodyDynamicsWorld& world = *e.world;
  world.setGravity(to_bt(to_eigen(m.gravity)));
  world.getSolverInfo().m_numIterations = options.solver_iterations;
  world.getSolverInfo().m_frictionCFM = options.friction_cfm;
  // Bullet's split impulse corrects positions through pseudo-velocities that multibodies do not
  // integrate: a limit or contact that starts violated (Ant's ankles start outside their ranges)
  // would never be corrected. Baumgarte correction in the velocity solve instead.
  world.getSolverInfo().m_splitImpulse = 0;
  world.addMultiBody(&mb);
  // Bullet solves a link's constraints (limits, gears) only in its collider's simulation island:
  // a link without one (a massless joint link, a rotor, a body without colliding geoms) would
  // have its limits silently skipped. Such links get a tiny collider that touches nothing.
  // (Turning island splitting off instead drops every multibody constraint in Bullet 3.24.)
  const auto add_placeholder = [&](btMultiBody* owner, int bt_link) {
    auto shape = std::make_unique<btSphereShape>(1e-3);
    auto collider = std::make_unique<btMultiBodyLinkCollider>(owner, bt_link);
    collider->setCollisionShape(shape.get());
    collider->setUserIndex(0);
    collider->setUserIndex2(0);  // no contype, no conaffinity: the pair filter refuses it
    collider->setUserIndex3(0);
    world.addCollisionObject(collider.get(), btBroadphaseProxy::DefaultFilter,
                             btBroadphaseProxy::AllFilter);
    if (bt_link < 0)
      owner->setBaseCollider(collider.get());
    else
      owner->getLink(bt_link).m_collider = collider.get();
    e.shapes.push_back(std::move(shape));
    e.objects.push_back(std::move(collider));
  };

  // Joint limits, in Bullet's coordinate (qpos - ref).
  for (std::size_t ji = 0; ji < m.joints.size(); ++ji) {
    const auto& j = m.joints[ji];
    if (!j.range || j.type == JointType::free)
      continue;
    auto limit = std::make_unique<btMultiBodyJointLimitConstraint>(
        &mb, joint_link_[ji] - 1, j.range->low - j.ref, j.range->high - j.ref);
    world.addMultiBodyConstraint(limit.get());
    e.constraints.push_back(std::move(limit));
  }

  // Armature as rotors: a separate fixed-base body of massless links, each spinning about its own
  // axis with inertia A, its velocity tied to its joint's by a gear constraint (ratio 1). Its
  // kinetic energy is A qdot^2 / 2, MuJoCo's armature term, and it exerts nothing on the parent.
  {
    std::vector<std::size_t> geared;
    for (std::size_t ji = 0; ji < m.joints.size(); ++ji) {
      if (m.joints[ji].type == JointType::hinge && m.joints[ji].armature > 0)
        geared.push_back(ji);
    }
    if (!geared.empty()) {
      e.rotors = std::make_unique<btMultiBody>(static_cast<int>(geared.size()), 0.0,
                                               btVector3(0, 0, 0), true, false);
      for (std::size_t r = 0; r < geared.size(); ++r) {
        const double a = m.joints[geared[r]].armature;
        e.rotors->setupRevolute(static_cast<int>(r), 0.0, btVector3(a, a, a), -1,
                                btQuaternion(0, 0, 0, 1), btVector3(0, 0, 1), btVector3(0, 0, 0),
                                btVector3(0, 0, 0), true);
      }
      e.rotors->finalizeMultiDof();
      e.rotors->setLinearDamping(0);
      e.rotors->setAngularDamping(0);
      e.rotors->setMaxCoordinateVelocity(1e6);
      e.rotors->setCanSleep(false);
      e.rotors->setHasSelfCollision(false);
      world.addMultiBody(e.rotors.get());
      for (std::size_t r = 0; r < geared.size(); ++r) {
        auto gear = std::make_unique<btMultiBodyGearConstraint>(
            &mb, joint_link_[geared[r]] - 1, e.rotors.get(), static_cast<int>(r),
            btVector3(0, 0, 0), btVector3(0, 0, 0), btMatrix3x3::getIdentity(),
            btMatrix3x3::getIdentity());
        gear->setGearRatio(-1.0);  // qdot_joint - qdot_rotor = 0
        gear->setErp(0.0);         // velocities only: the rotor's angle means nothing
        gear->setMaxAppliedImpulse(1e6);
        world.addMultiBodyConstraint(gear.get());
        e.constraints.push_back(std::move(gear));
        rotor_joints_.push_back(static_cast<int>(geared[r]));
        add_placeholder(e.rotors.get(), static_cast<int>(r));
      }
    }
  }

  // Weld groups for the contact filter.
  e.filter.weld.assign(nbody, 0);
  e.filter.weld_parent.assign(nbody, -1);
  for (std::size_t b = 1; b < nbody; ++b) {
    const auto& body = m.bodies[b];
    e.filter.weld[b] = body.joints.empty() ? e.filter.weld[static_cast<std::size_t>(body.parent)]
                                           : static_cast<int>(b);
  }
  for (std::size_t b = 1; b < nbody; ++b) {
    const int root = e.filter.weld[b];
    if (root == static_cast<int>(b)) {
      e.filter.weld_parent[b] = e.filter.weld[static_cast<std::size_t>(m.bodies[b].parent)];
    }
  }
  for (std::size_t b = 1; b < nbody; ++b)
    e.filter.weld_parent[b] = e.filter.weld_parent[static_cast<std::size_t>(e.filter.weld[b])];
  world.getPairCache()->setOverlapFilterCallback(&e.filter);

  links_.resize(plans.size());
  for (std::size_t i = 0; i < plans.size(); ++i)
    links_[i] = plans[i].link;

  {
    // The static geoms: planes only (the floor); others must not collide (CartPole's rail).
    double floor_friction = 0;
    for (const auto& g : m.geoms) {
      if (g.body != 0 || !g.collides || !m.contact)
        continue;
      if (g.type != envs::GeomType::plane) {
        throw Error(where + g.source.where() +
                    ": a colliding static geom other than a plane is "
                    "not supported by the bullet backend");
      }
      const Vector3d normal = to_eigen_quat(g.quat).toRotationMatrix().col(2);
      auto shape = std::make_unique<btStaticPlaneShape>(to_bt(normal), normal.dot(to_eigen(g.pos)));
      auto object = std::make_unique<btCollisionObject>();
      object->setCollisionShape(shape.get());
      // Bullet multiplies the two frictions of a contact, MuJoCo takes the larger: the floor
      // gets 1 and each link the larger of its own and the floor's.
      object->setFriction(1.0);
      object->setRestitution(0.0);
      object->setUserIndex(0);
      object->setUserIndex2(g.contype);
      object->setUserIndex3(g.conaffinity);
      floor_friction = std::max(floor_friction, g.friction);
      world.addCollisionObject(object.get(), btBroadphaseProxy::StaticFilter,
                               btBroadphaseProxy::AllFilter);
      e.shapes.push_back(std::move(shape));
      e.objects.push_back(std::move(object));
    }
    // One compound shape per mass-carrying link, from its body's colliding geoms.
    for (std::size_t i = 0; i < links_.size(); ++i) {
      Link& link = links_[i];
      const int b = link.body;
      if (i == 0 && !floating_base_)
        continue;  // the fixed base: the world
      if (!m.contact || body_last_link_[static_cast<std::size_t>(b)] != static_cast<int>(i)) {
        add_placeholder(&mb, static_cast<int>(i) - 1);
        continue;
      }
      const auto& body = m.bodies[static_cast<std::size_t>(b)];
      auto compound = std::make_unique<btCompoundShape>();
      double friction = floor_friction;
      int contype = -1, conaffinity = -1;
      for (int gi : body.geoms) {
        const auto& g = m.geoms[static_cast<std::size_t>(gi)];
        if (!g.collides)
          continue;
        if ((contype >= 0 && contype != g.contype) ||
            (conaffinity >= 0 && conaffinity != g.conaffinity)) {
          throw Error(where + g.source.where() +
                      ": geoms of one body with different contype/conaffinity are not supported");
        }
        contype = g.contype;
        conaffinity = g.conaffinity;
        friction = std::max(friction, g.friction);
        std::unique_ptr<btCollisionShape> child;
        switch (g.type) {
          case envs::GeomType::sphere:
            child = std::make_unique<btSphereShape>(g.radius);
            break;
          case envs::GeomType::capsule:
            child = std::make_unique<btCapsuleShapeZ>(g.radius, 2 * g.half_length);
            break;
          case envs::GeomType::box: {
            auto box = std::make_unique<btBoxShape>(to_bt(to_eigen(g.half_extents)));
            box->setMargin(0.001);
            child = std::move(box);
            break;
          }
          case envs::GeomType::plane:
            throw Error(where + g.source.where() + ": a plane on a moving body");
        }
        // The geom's frame in the link frame.
        const Matrix3d& rb = body_rotation[static_cast<std::size_t>(b)];
        const Vector3d world_pos = body_origin[static_cast<std::size_t>(b)] + rb * to_eigen(g.pos);
        const Matrix3d world_rot = rb * to_eigen_quat(g.quat).toRotationMatrix();
        btTransform local;
        local.setOrigin(to_bt(link.rotation0.transpose() * (world_pos - link.origin0)));
        local.setRotation(to_bt(Quaterniond(Matrix3d(link.rotation0.transpose() * world_rot))));
        compound->addChildShape(local, child.get());
        e.shapes.push_back(std::move(child));
      }
      if (contype < 0) {  // nothing of this body collides
        add_placeholder(&mb, static_cast<int>(i) - 1);
        continue;
      }
      auto collider = std::make_unique<btMultiBodyLinkCollider>(&mb, static_cast<int>(i) - 1);
      collider->setCollisionShape(compound.get());
      btTransform pose;
      pose.setOrigin(to_bt(link.origin0));
      pose.setRotation(to_bt(Quaterniond(link.rotation0)));
      collider->setWorldTransform(pose);
      collider->setFriction(friction);
      collider->setRestitution(0.0);
      collider->setUserIndex(b);
      collider->setUserIndex2(contype);
      collider->setUserIndex3(conaffinity);
      world.addCollisionObject(collider.get(), btBroadphaseProxy::DefaultFilter,
                               btBroadphaseProxy::AllFilter);
      if (i == 0)
        mb.setBaseCollider(collider.get());
      else
        mb.getLink(static_cast<int>(i) - 1).m_collider = collider.get();
      link.collider = collider.get();
      e.shapes.push_back(std::move(compound));
      e.objects.push_back(std::move(collider));
    }
  }
  actuator_forces_.assign(static_cast<std::size_t>(m.nv), 0.0);
  e.world_to_local.resize(nlinks + 1);
  e.local_origin.resize(nlinks + 1);
  e.omega.resize(static_cast<std::size_t>(nlinks + 1));
  e.velocity.resize(static_cast<std::size_t>(nlinks + 1));
  set_state(m.qpos0, std::vector<double>(static_cast<std::size_t>(m.nv), 0.0));
}

void BulletWorld::set_state(std::span<const double> qpos, std::span<const double> qvel) {
  const envs::TaskModel& m = model_;
  if (qpos.size() != static_cast<std::size_t>(m.nq) ||
      qvel.size() != static_cast<std::size_t>(m.nv)) {
    throw Error("bullet: set_state needs " + std::to_string(m.nq) + " qpos and " +
                std::to_string(m.nv) + " qvel values");
  }
  btMultiBody& mb = *engine_->body;
  for (std::size_t ji = 0; ji < m.joints.size(); ++ji) {
    const auto& j = m.joints[ji];
    const auto qa = static_cast<std::size_t>(j.qpos_address);
    const auto va = static_cast<std::size_t>(j.dof_address);
    if (j.type == JointType::free) {
      const std::size_t b = static_cast<std::size_t>(j.body);
      const Quaterniond body_quat =
          Quaterniond(qpos[qa + 3], qpos[qa + 4], qpos[qa + 5], qpos[qa + 6]).normalized();
      const Matrix3d rb = body_quat.toRotationMatrix();
      const Matrix3d axes = to_eigen(body_principal_[b]);
      const Vector3d com = rb * to_eigen(model_.bodies[b].com);
      const Vector3d origin(qpos[qa], qpos[qa + 1], qpos[qa + 2]);
      mb.setBasePos(to_bt(Vector3d(origin + com)));
      mb.setWorldToBaseRot(to_bt((body_quat * Quaterniond(axes)).conjugate()));
      const Vector3d omega = rb * Vector3d(qvel[va + 3], qvel[va + 4], qvel[va + 5]);
      const Vector3d v_origin(qvel[va], qvel[va + 1], qvel[va + 2]);
      mb.setBaseVel(to_bt(Vector3d(v_origin + omega.cross(com))));
      mb.setBaseOmega(to_bt(omega));
    } else {
      const int link = joint_link_[ji] - 1;
      mb.setJointPos(link, qpos[qa] - j.ref);
      mb.setJointVel(link, qvel[va]);
    }
  }
  if (engine_->rotors) {
    for (std::size_t r = 0; r < rotor_joints_.size(); ++r) {
      const auto& j = m.joints[static_cast<std::size_t>(rotor_joints_[r])];
      engine_->rotors->setJointPos(static_cast<int>(r), 0.0);
      engine_->rotors->setJointVel(static_cast<int>(r),
                                   qvel[static_cast<std::size_t>(j.dof_address)]);
    }
  }
  kinematics_stale_ = true;  // and the colliders must follow the new state now
  refresh_kinematics();
  // Forget the contacts of the previous state: a reset must not depend on the last episode.
  btMultiBodyDynamicsWorld& world = *engine_->world;
  for (auto& object : engine_->objects) {
    if (object->getBroadphaseHandle()) {
      world.getBroadphase()->getOverlappingPairCache()->cleanProxyFromPairs(
          object->getBroadphaseHandle(), world.getDispatcher());
    }
  }
  std::fill(actuator_forces_.begin(), actuator_forces_.end(), 0.0);
}

void BulletWorld::refresh_kinematics() const {
  if (!kinematics_stale_)
    return;
  kinematics_stale_ = false;
  auto& e = *engine_;
  btMultiBody& mb = *e.body;
  mb.forwardKinematics(e.world_to_local, e.local_origin);
  mb.updateCollisionObjectWorldTransforms(e.world_to_local, e.local_origin);
  mb.compTreeLinkVelocities(e.omega.data(), e.velocity.data());
  for (std::size_t i = 0; i < links_.size(); ++i) {
    Link& link = links_[i];
    const int k = static_cast<int>(i);
    link.rotation = from_bt(e.world_to_local[k]).conjugate().toRotationMatrix();
    link.origin = from_bt(e.local_origin[k]);
    // compTreeLinkVelocities gives each link's velocities in its own frame.
    link.angular = link.rotation * from_bt(e.omega[i]);
    link.linear = link.rotation * from_bt(e.velocity[i]);
  }
}

void BulletWorld::get_state(std::span<double> qpos, std::span<double> qvel) const {
  const envs::TaskModel& m = model_;
  const btMultiBody& mb = *engine_->body;
  for (std::size_t ji = 0; ji < m.joints.size(); ++ji) {
    const auto& j = m.joints[ji];
    const auto qa = static_cast<std::size_t>(j.qpos_address);
    const auto va = static_cast<std::size_t>(j.dof_address);
    if (j.type == JointType::free) {
      const std::size_t b = static_cast<std::size_t>(j.body);
      // The body's quaternion from the base's, so it stays as continuous as Bullet's.
      const Quaterniond base = from_bt(mb.getWorldToBaseRot()).conjugate();
      const Quaterniond body_quat = base * Quaterniond(to_eigen(body_principal_[b])).conjugate();
      const Matrix3d rb = body_quat.toRotationMatrix();
      const Vector3d com = rb * to_eigen(model_.bodies[b].com);
      const Vector3d origin = from_bt(mb.getBasePos()) - com;
      const Vector3d omega = from_bt(mb.getBaseOmega());
      const Vector3d v_origin = from_bt(mb.getBaseVel()) - omega.cross(com);
      const Vector3d omega_local = rb.transpose() * omega;
      for (int k = 0; k < 3; ++k) {
        qpos[qa + static_cast<std::size_t>(k)] = origin[k];
        qvel[va + static_cast<std::size_t>(k)] = v_origin[k];
        qvel[va + 3 + static_cast<std::size_t>(k)] = omega_local[k];
      }
      qpos[qa + 3] = body_quat.w();
      qpos[qa + 4] = body_quat.x();
      qpos[qa + 5] = body_quat.y();
      qpos[qa + 6] = body_quat.z();
    } else {
      const int link = joint_link_[ji] - 1;
      qpos[qa] = mb.getJointPos(link) + j.ref;
      qvel[va] = mb.getJointVel(link);
    }
  }
}

void BulletWorld::step(std::span<const double> ctrl) {
  const envs::TaskModel& m = model_;
  btMultiBody& mb = *engine_->body;
  mb.clearForcesAndTorques();
  std::fill(actuator_forces_.begin(), actuator_forces_.end(), 0.0);
  for (std::size_t a = 0; a < m.actuators.size(); ++a) {
    const auto& act = m.actuators[a];
    const auto& j = m.joints[static_cast<std::size_t>(act.joint)];
    const double torque = act.gear * ctrl[a];
    actuator_forces_[static_cast<std::size_t>(j.dof_address)] += torque;
    mb.addJointTorque(joint_link_[static_cast<std::size_t>(act.joint)] - 1, torque);
  }
  // Passive joint forces, as MuJoCo's: -damping * qdot - stiffness * (q - springref).
  for (std::size_t ji = 0; ji < m.joints.size(); ++ji) {
    const auto& j = m.joints[ji];
    if (j.type == JointType::free || (j.damping == 0 && j.stiffness == 0))
      continue;
    const int link = joint_link_[ji] - 1;
    const double q = mb.getJointPos(link) + j.ref;
    mb.addJointTorque(link, -j.damping * mb.getJointVel(link) - j.stiffness * (q - j.springref));
  }
  engine_->world->stepSimulation(m.timestep, 0, m.timestep);
  kinematics_stale_ = true;  // Bullet moved the colliders itself
}

BodyPose BulletWorld::body_pose(int body) const {
  refresh_kinematics();
  BodyPose pose;
  if (body == 0) {
    pose.rotation = to_array(Matrix3d(Matrix3d::Identity()));
    return pose;
  }
  const std::size_t b = static_cast<std::size_t>(body);
  const Link& link = links_[static_cast<std::size_t>(last_link_of(body))];
  const Matrix3d rb = link.rotation * to_eigen(body_principal_[b]).transpose();
  pose.rotation = to_array(rb);
  pose.com = to_array(link.origin);
  pose.origin = to_array(Vector3d(link.origin - rb * to_eigen(model_.bodies[b].com)));
  pose.angular = to_array(link.angular);
  pose.com_velocity = to_array(link.linear);
  return pose;
}

std::array<envs::Vec3, 2> BulletWorld::contact_wrench(int body) const {
  refresh_kinematics();
  Vector3d torque = Vector3d::Zero(), force = Vector3d::Zero();
  if (body <= 0)
    return {to_array(torque), to_array(force)};
  const Link& link = links_[static_cast<std::size_t>(last_link_of(body))];
  if (!link.collider)
    return {to_array(torque), to_array(force)};
  btCollisionDispatcher& dispatcher = engine_->dispatcher;
  const double dt = model_.timestep;
  for (int i = 0; i < dispatcher.getNumManifolds(); ++i) {
    const btPersistentManifold* manifold = dispatcher.getManifoldByIndexInternal(i);
    const bool is_a = manifold->getBody0() == link.collider;
    const bool is_b = manifold->getBody1() == link.collider;
    if (!is_a && !is_b)
      continue;
    for (int c = 0; c < manifold->getNumContacts(); ++c) {
      const btManifoldPoint& p = manifold->getContactPoint(c);
      // Bullet's normal points from B towards A: the impulses push A along it, B against it.
      Vector3d f = from_bt(p.m_normalWorldOnB) * p.m_appliedImpulse +
                   from_bt(p.m_lateralFrictionDir1) * p.m_appliedImpulseLateral1 +
                   from_bt(p.m_lateralFrictionDir2) * p.m_appliedImpulseLateral2;
      f /= dt;
      if (is_b)
        f = -f;
      const Vector3d at = from_bt(is_a ? p.m_positionWorldOnA : p.m_positionWorldOnB);
      force += f;
      torque += (at - link.origin).cross(f);
    }
  }
  return {to_array(torque), to_array(force)};
}

double BulletWorld::total_mass() const {
  const btMultiBody& mb = *engine_->body;
  double mass = mb.hasFixedBase() ? 0.0 : mb.getBaseMass();
  for (int i = 0; i < mb.getNumLinks(); ++i)
    mass += mb.getLinkMass(i);
  return mass;
}

}  // namespace bcpo::bullet
