// The mapping server's subscriptions: statistics, live skeletons and meshes of the maps that
// changed, to native clients that subscribed (docs/protocol.md).

#include <fmt/format.h>

#include "hybridmap/core/log.h"
#include "hybridmap/io/gltf.h"
#include "hybridmap/server/mapping_server.h"

namespace hybridmap {

namespace native = net::native;

Status MappingServer::Publish(
    std::uint32_t channels, std::map<std::string, std::uint64_t>* published,
    const std::function<Status(native::MessageType, const std::vector<std::uint8_t>&)>& send) {
  if (channels & native::kChannelStats) {
    nlohmann::json j = nlohmann::json::array();
    for (const SessionStats& s : Sessions()) {
      j.push_back(SessionStatsJson(s));
    }
    HM_RETURN_IF_ERROR(send(native::MessageType::kStats, native::EncodeText(j.dump())));
  }
  if (channels & native::kChannelSkeletons) {
    std::vector<std::shared_ptr<Session>> sessions;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const auto& [id, session] : sessions_) sessions.push_back(session);
    }
    for (const auto& session : sessions) {
      const std::string json = session->LatestSkeletonsJson();
      if (!json.empty())
        HM_RETURN_IF_ERROR(send(native::MessageType::kSkeletons, native::EncodeText(json)));
    }
  }
  if (channels & native::kChannelMesh) {
    std::vector<std::pair<std::string, std::shared_ptr<MapSink>>> sinks;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const auto& [name, sink] : sinks_) sinks.emplace_back(name, sink);
    }
    for (const auto& [name, sink] : sinks) {
      native::MapUpdate update;
      update.map_name = name;
      {
        std::lock_guard<std::mutex> lock(sink->mutex);
        if (sink->maps->tsdf() == nullptr || sink->fused == 0) continue;
        const auto it = published->find(name);
        if (it != published->end() && it->second == sink->fused) continue;
        update.frames_fused = sink->fused;
        StatusOr<std::string> glb = EncodeGlb(sink->maps->tsdf()->ExtractMesh());
        if (!glb.ok()) continue;
        update.glb.assign(glb->begin(), glb->end());
      }
      if (update.glb.size() > limits_.max_message_bytes - 1024) {
        HM_LOG_WARN("map {} is too large to publish ({} bytes)", name, update.glb.size());
        continue;
      }
      HM_RETURN_IF_ERROR(send(native::MessageType::kMapUpdate, native::EncodeMapUpdate(update)));
      (*published)[name] = update.frames_fused;
    }
  }
  return Status::Ok();
}

}  // namespace hybridmap
