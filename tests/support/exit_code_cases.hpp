#pragma once
// The README's exit-code table as runnable cases: for every command and every exit code its row
// names, the invocations that must end with that code. Placeholders in `args` are files the
// walker prepares ({log}, {bad_log}, {bench}, {store}, {bad_store}, {dbc}, {bad_dbc}, {bad_toml},
// {missing}, {no_dir}, {store_dir}, {out}, {key} (a 0600 command key), {open_key} (the same, 0644),
// {cli} (the built anglegw: a case may start a gateway in the background first); `vcan` cases
// need vcan0 and run in the vcan tests.

#include <string>
#include <string_view>
#include <vector>

namespace anglegw::test {

struct ExitCodeCase {
  std::string_view command;  // the README's first column, without backquotes
  int code;
  std::string_view args;     // after `anglegw`
  std::string_view why;
  bool vcan = false;
};

inline const std::vector<ExitCodeCase>& exit_code_cases() {
  static const std::vector<ExitCodeCase> cases{
      {"run", 0, "run --replay {log} --output {out} --calib {missing}", "a replay that read every line"},
      {"run", 0, "run --iface-in vcan0 --iface-out vcan0 --duration 0.5 --calib {missing}", "--duration ended", true},
      {"run", 1, "run --replay {bad_log} --output {out} --calib {missing}", "malformed lines skipped"},
      {"run", 1, "run --replay {log} --output {out} --calib {bad_store}", "a malformed store"},
      {"run", 1, "run --config {bad_toml} --replay {log} --output {out}", "a malformed config"},
      {"run", 1, "run --dbc {bad_dbc} --replay {log} --output {out} --calib {missing}", "a malformed DBC"},
      {"run", 1, "run --replay {log} --output {out} --calib {missing} --command-key {open_key}",
       "a world-readable command key"},
      {"run", 2, "run --mode sideways", "a bad flag value"},
      {"run", 2, "run --no-such-flag", "an unknown flag"},
      {"run", 3, "run --dbc {missing} --replay {log} --output {out} --calib {missing}", "a DBC that is not there"},
      {"run", 3, "run --replay {log} --output {out} --calib {store_dir}", "a store that cannot be read"},
      {"run", 3, "run --config {missing} --replay {log} --output {out}", "a config that is not there"},
      {"run", 3, "run --replay {missing} --output {out} --calib {missing}", "a log that is not there"},
      {"run", 3, "run --replay {log} --output {no_dir}/out.log --calib {missing}", "an output that cannot be written"},
      {"run", 3, "run --iface-in nosuch0 --iface-out nosuch0 --calib {missing}", "an interface that does not exist"},

      {"simulate", 0, "simulate --output {out} --duration 0.1", "a log written"},
      {"simulate", 0, "simulate --iface vcan0 --duration 0.2 --rate 100", "frames sent", true},
      {"simulate", 1, "simulate --config {bad_toml} --output {out}", "a malformed model file"},
      {"simulate", 1, "simulate --dbc {bad_dbc} --output {out} --duration 0.1", "a malformed DBC"},
      {"simulate", 2, "simulate --duration 0.1", "neither --iface nor --output"},
      {"simulate", 2, "simulate --rate 0 --output {out}", "a value out of range"},
      {"simulate", 3, "simulate --output {no_dir}/s.log --duration 0.1", "an output that cannot be written"},
      {"simulate", 3, "simulate --config {missing} --output {out}", "a model file that is not there"},
      {"simulate", 3, "simulate --iface nosuch0 --duration 0.1", "an interface that does not exist"},

      {"calibrate", 0, "calibrate --log {bench} --calib {out}", "calibrated and written"},
      {"calibrate", 1, "calibrate --log {log}", "no reference frames"},
      {"calibrate", 1, "calibrate --log {bench} --calib {bad_store}", "a malformed store is not overwritten"},
      {"calibrate", 2, "calibrate --method magic --log {bench}", "a bad --method"},
      {"calibrate", 2, "calibrate", "neither --log nor --iface"},
      {"calibrate", 3, "calibrate --log {missing}", "a log that is not there"},
      {"calibrate", 3, "calibrate --log {bench} --calib {no_dir}/c.json", "a store that cannot be written"},
      {"calibrate", 3, "calibrate --iface nosuch0 --duration 1", "an interface that does not exist"},

      {"report", 0, "report --log {bench} --calib {store} --output {out}", "the report written"},
      {"report", 1, "report --log {bench} --calib {bad_store} --output {out}", "a malformed store"},
      {"report", 2, "report --log {bench}", "no --output"},
      {"report", 3, "report --log {missing} --output {out}", "a log that is not there"},
      {"report", 3, "report --log {bench} --calib {store} --output {no_dir}/r.html", "a report that cannot be written"},

      {"dbc check", 0, "dbc check {dbc}", "parsed"},
      {"dbc check", 1, "dbc check {bad_dbc}", "a syntax error"},
      {"dbc check", 2, "dbc check", "no file"},
      {"dbc check", 3, "dbc check {missing}", "not there"},
      {"dbc dump", 0, "dbc dump {dbc}", "dumped"},
      {"dbc dump", 1, "dbc dump {bad_dbc}", "a syntax error"},
      {"dbc dump", 2, "dbc dump", "no file"},
      {"dbc dump", 3, "dbc dump {missing}", "not there"},
      {"dbc decode", 0, "dbc decode {dbc} {log}", "decoded"},
      {"dbc decode", 1, "dbc decode {dbc} {bad_log}", "malformed lines"},
      {"dbc decode", 2, "dbc decode", "no DBC"},
      {"dbc decode", 3, "dbc decode {dbc} {missing}", "a log that is not there"},
      {"dbc decode", 3, "dbc decode {missing} {log}", "a DBC that is not there"},
      {"dbc encode", 0, "dbc encode {dbc} ANGLE_OUT ANGLE=12.5 --fill", "encoded"},
      {"dbc encode", 1, "dbc encode {dbc} ANGLE_OUT ANGLE=1e9 --fill", "out of range"},
      {"dbc encode", 2, "dbc encode {dbc} NO_SUCH_MESSAGE", "an unknown message"},
      {"dbc encode", 2, "dbc encode {dbc} ANGLE_OUT NO_SUCH_SIGNAL=1 --fill", "an unknown signal"},
      {"dbc encode", 3, "dbc encode {missing} ANGLE_OUT ANGLE=1", "not there"},
      {"dbc doc", 0, "dbc doc {dbc}", "rendered"},
      {"dbc doc", 1, "dbc doc {bad_dbc}", "a syntax error"},
      {"dbc doc", 2, "dbc doc", "no file"},
      {"dbc doc", 3, "dbc doc {missing}", "not there"},

      {"command", 0,
       "run --iface-in vcan0 --iface-out vcan0 --duration 5 --calib {out}.json --command-key {key} > /dev/null 2>&1 & "
       "{cli} command --iface vcan0 --key {key} --timeout 4 nop",
       "a NOP answered DONE by a keyed gateway", true},
      {"command", 1,
       "run --iface-in vcan0 --iface-out vcan0 --duration 5 --calib {out}.json > /dev/null 2>&1 & "
       "{cli} command --iface vcan0 --key {key} --timeout 4 set-zero",
       "refused (no key, or no valid angle)", true},
      {"command", 1, "command --iface vcan0 --key {open_key} set-zero", "a world-readable key file"},
      {"command", 2, "command --iface vcan0 jump", "an unknown command"},
      {"command", 2, "command --iface vcan0 set-zero", "no --key for an authenticated command"},
      {"command", 3, "command --iface vcan1 --timeout 0.3 nop", "no CALIB_ACK within the timeout", true},
      {"command", 3, "command --iface nosuch0 nop", "an interface that does not exist"},

      {"monitor", 0, "monitor --iface vcan0 --count 1", "one frame printed", true},
      {"monitor", 2, "monitor --iface an-interface-name-too-long", "an invalid interface name"},
      {"monitor", 3, "monitor --iface nosuch0", "an interface that does not exist"},
  };
  return cases;
}

}  // namespace anglegw::test
