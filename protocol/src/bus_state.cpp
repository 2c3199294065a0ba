// Bus state from kernel error frames (linux/can/error.h).

#include "anglegw/protocol/bus_state.hpp"

#include <linux/can/error.h>

namespace anglegw::protocol {

static_assert(kErrTxTimeout == CAN_ERR_TX_TIMEOUT && kErrLostArbitration == CAN_ERR_LOSTARB &&
              kErrController == CAN_ERR_CRTL && kErrProtocol == CAN_ERR_PROT &&
              kErrTransceiver == CAN_ERR_TRX && kErrNoAck == CAN_ERR_ACK && kErrBusOff == CAN_ERR_BUSOFF &&
              kErrBusError == CAN_ERR_BUSERROR && kErrRestarted == CAN_ERR_RESTARTED);
static_assert(kCtrlRxOverflow == CAN_ERR_CRTL_RX_OVERFLOW && kCtrlTxOverflow == CAN_ERR_CRTL_TX_OVERFLOW &&
              kCtrlRxWarning == CAN_ERR_CRTL_RX_WARNING && kCtrlTxWarning == CAN_ERR_CRTL_TX_WARNING &&
              kCtrlRxPassive == CAN_ERR_CRTL_RX_PASSIVE && kCtrlTxPassive == CAN_ERR_CRTL_TX_PASSIVE &&
              kCtrlActive == CAN_ERR_CRTL_ACTIVE);

std::string_view to_string(BusState state) {
  switch (state) {
    case BusState::kErrorActive: return "error-active";
    case BusState::kErrorWarning: return "error-warning";
    case BusState::kErrorPassive: return "error-passive";
    case BusState::kBusOff: return "bus-off";
  }
  return "unknown";
}

BusStateChange apply_error_frame(BusStatus& status, const Frame& frame) {
  BusStateChange change{status.state, status.state, false};
  if (!frame.is_error()) return change;
  const std::uint32_t classes = frame.id;
  const std::uint8_t ctrl = frame.length > 1 ? frame.data[1] : 0;
  status.last_error_class = classes;
  status.last_error_ns = frame.timestamp_ns;
  if ((classes & kErrCounters) != 0 && frame.length >= 8) {
    status.tx_error_count = frame.data[6];
    status.rx_error_count = frame.data[7];
  }
  if ((classes & kErrRestarted) != 0) {
    status.state = BusState::kErrorActive;
    ++status.restarts;
    change.restarted = true;
  } else if ((classes & kErrBusOff) != 0) {
    if (status.state != BusState::kBusOff) ++status.bus_off_count;
    status.state = BusState::kBusOff;
  } else if ((classes & kErrController) != 0) {
    if ((ctrl & (kCtrlRxPassive | kCtrlTxPassive)) != 0) {
      status.state = BusState::kErrorPassive;
    } else if ((ctrl & (kCtrlRxWarning | kCtrlTxWarning)) != 0) {
      status.state = BusState::kErrorWarning;
    } else if ((ctrl & kCtrlActive) != 0) {
      status.state = BusState::kErrorActive;
    }
  }
  change.after = status.state;
  return change;
}

}  // namespace anglegw::protocol
