#include "probeforge/bake/tessellation_threads.h"

#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include <algorithm>

#include "parallel_for.h"
#include "probeforge/runtime/tessellation_morph.h"

namespace probeforge::bake {

std::uint32_t tessellation_threads() {
  // The limit (--threads) may be above the cores; TBB runs no more threads than its arena has.
  const std::size_t limit = tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism);
  const std::size_t arena = std::size_t(std::max(1, tbb::this_task_arena::max_concurrency()));
  return std::uint32_t(std::max<std::size_t>(1, std::min(limit, arena)));
}

runtime::TallyTotals cull_and_tally_parts(const runtime::TessellationMesh& mesh,
                                          const runtime::TessellationCamera& camera,
                                          const runtime::LodSettings& settings,
                                          std::vector<runtime::TriangleTally>& out) {
  constexpr std::size_t kRun = 4096;  // tens of microseconds of work a task
  out.resize(mesh.triangle_count);
  const std::size_t runs = (mesh.triangle_count + kRun - 1) / kRun;
  std::vector<runtime::TallyTotals> totals(runs);  // a total a run: no shared counter
  detail::parallel_for_each_index(runs, [&](std::size_t r) {
    totals[r] = runtime::cull_and_tally_triangles(mesh, camera, settings, out, r * kRun,
                                                  std::min(mesh.triangle_count, (r + 1) * kRun));
  });
  runtime::TallyTotals sum;
  for (const runtime::TallyTotals& t : totals) sum += t;
  return sum;
}

void tessellate_parts(const runtime::TessellationMesh& mesh, const std::vector<runtime::TriangleTally>& tallies,
                      const runtime::PoolAllocation& allocation, const std::vector<runtime::TessellationWork>& work,
                      const std::vector<runtime::TessellationPart>& parts, const runtime::Displacement& displace,
                      std::vector<formats::SubdVertex>& vertex_pool, std::vector<std::uint32_t>& index_pool,
                      runtime::TessellatePath path, runtime::MorphingVertices morphing) {
  const std::span<const runtime::TessellationWork> items(work);
  detail::parallel_for_each_index(parts.size(), [&](std::size_t k) {
    const runtime::TessellationPart& p = parts[k];
    runtime::tessellate_items(mesh, tallies, allocation, items.subspan(p.first_item, p.end_item - p.first_item),
                              displace, vertex_pool, index_pool, path, morphing);
  });
}

std::uint64_t morph_parts(const runtime::TessellationMesh& mesh, const std::vector<runtime::TriangleTally>& tallies,
                          const runtime::PoolAllocation& allocation,
                          const std::vector<runtime::TessellationPart>& parts, const runtime::Displacement& displace,
                          std::vector<formats::SubdVertex>& vertex_pool, runtime::TessellatePath path) {
  std::vector<std::uint64_t> written(parts.size(), 0);  // a counter a part: no shared one
  detail::parallel_for_each_index(parts.size(), [&](std::size_t k) {
    written[k] = runtime::morph_triangles(mesh, tallies, allocation, displace, vertex_pool, parts[k].first_triangle,
                                          parts[k].end_triangle, path);
  });
  std::uint64_t sum = 0;
  for (const std::uint64_t w : written) sum += w;
  return sum;
}

}  // namespace probeforge::bake
