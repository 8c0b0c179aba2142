// Building RayScene's Embree scene: one geometry for a scene at rest; for a posed copy, a BVH
// per group of primitives that move together, over the rest positions, under a top level of
// instances that carry the groups' motions.
#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include "renderer/reference/raycast_groups.h"
#include "renderer/scene/pose.h"

namespace arealight {

namespace {

// A posed copy whose rest positions and motions cover its vertices and primitives.
bool carries_motions(const Scene& s) {
  return s.rest_positions && s.rest_positions->size() > s.vertices.size() &&
         s.motions.size() == s.primitives.size();
}

// An instance transform Embree can invert (a collapsed or non-finite one leaves its group out,
// as the rasteriser draws nothing of a collapsed object).
bool usable(const glm::mat4& m) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r)
      if (!std::isfinite(m[c][r])) return false;
  const float det = glm::determinant(glm::mat3(m));
  return std::abs(det) > 1e-30f && std::isfinite(det);
}

}  // namespace

void RayScene::map_triangles(const Scene& scene) {
  const std::size_t tris = scene.triangle_count();
  prim_of_.assign(tris, -1);
  for (std::size_t p = 0; p < scene.primitives.size(); ++p) {
    const Primitive& pr = scene.primitives[p];
    for (std::uint32_t t = pr.first_index / 3;
         t < (pr.first_index + pr.index_count) / 3 && t < tris; ++t) {
      prim_of_[t] = int(p);
    }
  }
  loose_.clear();
  for (std::size_t t = 0; t < tris; ++t)
    if (prim_of_[t] < 0) loose_.push_back(std::uint32_t(t));
}

void RayScene::drop_geometry() {
  if (scene_) rtcReleaseScene(scene_);
  scene_ = nullptr;
  groups_.clear();  // after the top level that places them
  rest_.reset();
  instanced_ = false;
}

void RayScene::attach_triangles(RTCScene into, const void* positions, std::size_t stride,
                                std::size_t vertex_count, const std::uint32_t* corners,
                                std::size_t triangles) {
  RTCGeometry g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
  rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, positions, 0, stride,
                             vertex_count);
  rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, corners, 0,
                             3 * sizeof(std::uint32_t), triangles);
  if (masks_) {
    rtcSetGeometryUserData(g, this);
    rtcSetGeometryIntersectFilterFunction(g, &RayScene::mask_filter);
    rtcSetGeometryOccludedFilterFunction(g, &RayScene::mask_filter);
  }
  rtcCommitGeometry(g);
  rtcAttachGeometry(into, g);
  rtcReleaseGeometry(g);
}

void RayScene::build_geometry(const Scene& scene) {
  drop_geometry();
  scene_ = rtcNewScene(device_);
  if (scene_ == nullptr) throw std::runtime_error("Embree: rtcNewScene failed");
  const std::size_t tris = scene.triangle_count();
  if (tris > 0)
    attach_triangles(scene_, scene.vertices.data(), sizeof(Vertex), scene.vertices.size(), scene.indices.data(), tris);
  rtcCommitScene(scene_);
  ++bvh_builds_;
  if (rtcGetDeviceError(device_) != RTC_ERROR_NONE)
    throw std::runtime_error("Embree: building the scene failed");
  map_triangles(scene);
}

std::vector<RayScene::GroupKey> RayScene::group_keys(const Scene& scene) {
  std::vector<GroupKey> keys(1);
  keys[0].rest = true;
  std::map<int, std::vector<std::size_t>> of_node;  // node -> its groups (one per motion)
  const glm::mat4 identity(1.0f);
  for (std::size_t p = 0; p < scene.primitives.size(); ++p) {
    const glm::mat4& m = scene.motions[p];
    if (m == identity) {
      keys[0].primitives.push_back(int(p));
      continue;
    }
    std::vector<std::size_t>& mine = of_node[scene.primitives[p].node];
    auto it = std::find_if(mine.begin(), mine.end(),
                           [&](std::size_t g) { return keys[g].motion == m; });
    if (it == mine.end()) {
      mine.push_back(keys.size());
      keys.push_back({false, m, {}});
      it = mine.end() - 1;
    }
    keys[*it].primitives.push_back(int(p));
  }
  return keys;
}

void RayScene::build_group_bvh(const Scene& scene, Group& g) {
  g.triangles.clear();
  for (int p : g.key.primitives) {
    const Primitive& pr = scene.primitives[std::size_t(p)];
    for (std::uint32_t t = pr.first_index / 3;
         t < (pr.first_index + pr.index_count) / 3 && t < prim_of_.size(); ++t) {
      if (prim_of_[t] == p) g.triangles.push_back(t);
    }
  }
  if (g.key.rest) g.triangles.insert(g.triangles.end(), loose_.begin(), loose_.end());
  g.corners.resize(3 * g.triangles.size());
  for (std::size_t i = 0; i < g.triangles.size(); ++i)
    for (std::size_t k = 0; k < 3; ++k)
      g.corners[3 * i + k] = scene.indices[3 * std::size_t(g.triangles[i]) + k];
  if (g.triangles.empty()) return;
  g.bvh = rtcNewScene(device_);
  if (g.bvh == nullptr) throw std::runtime_error("Embree: rtcNewScene failed");
  // The rest positions are padded by one element, so the last is read as 16 bytes safely.
  attach_triangles(g.bvh, rest_->data(), sizeof(glm::vec3), scene.vertices.size(), g.corners.data(),
                   g.triangles.size());
  rtcCommitScene(g.bvh);
  ++bvh_builds_;
}

void RayScene::build_top_level() {
  if (scene_) rtcReleaseScene(scene_);
  scene_ = rtcNewScene(device_);
  if (scene_ == nullptr) throw std::runtime_error("Embree: rtcNewScene failed");
  // Instance i places groups_[i]: a hit's instID names its group.
  for (std::size_t i = 0; i < groups_.size(); ++i) {
    const Group& g = *groups_[i];
    if (!g.bvh || !usable(g.key.motion)) continue;
    RTCGeometry inst = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_INSTANCE);
    rtcSetGeometryInstancedScene(inst, g.bvh);
    rtcSetGeometryTransform(inst, 0, RTC_FORMAT_FLOAT4X4_COLUMN_MAJOR, &g.key.motion[0][0]);
    rtcCommitGeometry(inst);
    rtcAttachGeometryByID(scene_, inst, unsigned(i));
    rtcReleaseGeometry(inst);
  }
  rtcCommitScene(scene_);
}

void RayScene::build_groups(const Scene& scene, std::vector<GroupKey> keys) {
  // Same groups as now, only moved: the instances' transforms and the top level.
  bool same = instanced_ && keys.size() == groups_.size();
  for (std::size_t i = 0; same && i < keys.size(); ++i) {
    same = keys[i].primitives == groups_[i]->key.primitives &&
           usable(keys[i].motion) == usable(groups_[i]->key.motion);
  }
  if (same) {
    bool moved = false;
    for (std::size_t i = 0; i < keys.size(); ++i) {
      Group& g = *groups_[i];
      if (g.key.motion == keys[i].motion) continue;
      g.key.motion = keys[i].motion;
      if (!g.bvh || !usable(g.key.motion)) continue;
      RTCGeometry inst = rtcGetGeometry(scene_, unsigned(i));
      rtcSetGeometryTransform(inst, 0, RTC_FORMAT_FLOAT4X4_COLUMN_MAJOR, &g.key.motion[0][0]);
      rtcCommitGeometry(inst);
      moved = true;
    }
    if (moved) rtcCommitScene(scene_);
  } else {
    // A group that holds the same primitives as one before keeps its BVH (built at rest, it does
    // not depend on the motion); the others are built.
    std::vector<std::unique_ptr<Group>> old = std::move(groups_);
    groups_.clear();
    for (GroupKey& key : keys) {
      auto it = std::find_if(old.begin(), old.end(), [&](const std::unique_ptr<Group>& g) {
        return g && g->key.rest == key.rest && g->key.primitives == key.primitives;
      });
      std::unique_ptr<Group> g;
      if (it != old.end()) {
        g = std::move(*it);
        g->key.motion = key.motion;
      } else {
        g = std::make_unique<Group>();
        g->key = std::move(key);
        build_group_bvh(scene, *g);
      }
      groups_.push_back(std::move(g));
    }
    build_top_level();
    old.clear();
    instanced_ = true;
  }
  if (rtcGetDeviceError(device_) != RTC_ERROR_NONE)
    throw std::runtime_error("Embree: building the scene failed");
}

void RayScene::sync_geometry(const Scene& scene) {
  // The vertex and index buffers are shared with Embree, not copied: rebuilt when the geometry
  // version changes or the arrays moved. A posed copy of the same shape and rest positions keeps
  // its groups' BVHs (they read the rest positions) and moves their instances.
  // A scene that gains or loses its alpha masks is rebuilt too (the filter is set per geometry).
  // A posed copy of few triangles is one geometry over its posed vertices, rebuilt as they move.
  const bool masks = scene.has_alpha_mask();
  const bool posed = carries_motions(scene) && scene.triangle_count() > flat_rebuild_triangles_;
  const bool same_arrays = scene_ && masks == masks_ && posed == instanced_ &&
                           vertices_ == scene.vertices.data() &&
                           indices_ == scene.indices.data() &&
                           vertex_count_ == scene.vertices.size() &&
                           index_count_ == scene.indices.size();
  const bool version = geometry_version_ != scene.geometry_version;
  if (!same_arrays || version) {
    masks_ = masks;
    if (!posed) {
      build_geometry(scene);
    } else {
      const bool same_shape =
          same_arrays && rest_ == scene.rest_positions &&
          geometry_shape(geometry_version_) == geometry_shape(scene.geometry_version);
      if (!same_shape) drop_geometry();
      try {
        if (!same_shape) {
          rest_ = scene.rest_positions;
          map_triangles(scene);
        }
        build_groups(scene, group_keys(scene));
      } catch (...) {
        drop_geometry();  // half built: the next sync starts afresh
        throw;
      }
    }
    const float scene_size = std::max(glm::length(scene.bounds.extent()), 1e-3f);
    eps_ = 1e-4f * scene_size;
    geometry_version_ = scene.geometry_version;
    vertices_ = scene.vertices.data();
    indices_ = scene.indices.data();
    vertex_count_ = scene.vertices.size();
    index_count_ = scene.indices.size();
  }
}

std::size_t RayScene::geometry_bytes() const {
  std::size_t b = prim_of_.size() * sizeof(int) + loose_.size() * sizeof(std::uint32_t);
  for (const auto& g : groups_) {
    // Its triangle map and index buffer, and the instance with the group's Embree bookkeeping.
    b += (g->triangles.size() + g->corners.size()) * sizeof(std::uint32_t) +
         kEmbreeBytesPerInstance;
  }
  return b;
}

std::size_t RayScene::bvh_count() const {
  if (!instanced_) return 1;
  std::size_t n = 0;
  for (const auto& g : groups_) n += g->bvh != nullptr;
  return n;
}

}  // namespace arealight
