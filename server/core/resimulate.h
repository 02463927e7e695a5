// Re-simulation (DESIGN "Inputs are aligned to ticks"): a stored session's
// frames, tick by tick, give the hands each tick applied; they are run again
// through a fresh scene of the same assembly (optionally with changed mate
// thresholds) into a new stored session. The session's own parts of each
// frame (hands, input identity, lateness, wall time, session/tracker/hand
// events) are kept; the scene's parts (part poses, contacts, guidance, scene
// events, state hash) are recomputed. With unchanged settings the new frames
// equal the originals byte for byte; otherwise the response names the first
// tick that differs and its first differing field.
#pragma once

#include "democap/v1/archive.pb.h"
#include "server/common/status.h"
#include "server/core/session_manager.h"

namespace democap::core {

// NOT_FOUND for an unknown session, FAILED_PRECONDITION for a live one or an
// assembly no longer in the catalog, INVALID_ARGUMENT for bad thresholds.
// Runs on the caller's thread (not a tick thread); may take a while.
Result<democap::v1::ResimulateResponse> Resimulate(SessionManager& manager,
                                                   const democap::v1::ResimulateRequest& request);

}  // namespace democap::core
