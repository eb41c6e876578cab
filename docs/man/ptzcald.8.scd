ptzcald(8)

# NAME

ptzcald - PTZ camera driver and online calibration daemon

# SYNOPSIS

*ptzcald* [*--config* _FILE_] [*--socket* _PATH_] [*--state-dir* _DIR_] [*--log-levels* _SPEC_]

*ptzcald* *--check-config* [*--config* _FILE_]

*ptzcald* *--version*

# DESCRIPTION

*ptzcald* owns a pan-tilt-zoom camera: the head (Pelco-D or VISCA over a serial
line, VISCA over IP, CANopen CiA 402 over SocketCAN, UVC PTZ controls, or the
built-in mock) and the camera that looks through it (V4L2, or the mock's
synthetic frames). It keeps the camera calibrated: a recalibration job moves
the head through a ring of poses at each configured zoom setting, grabs frames,
and self-calibrates from them (Kim and Hong's closed form, then a bundle
adjustment on the image measurements with the head's angles as priors). A
result is committed only when it is usable; the previous one stays otherwise.
Between jobs a monitor compares the frames around each move with what the
calibration predicts and reports drift.

Clients talk to it over a Unix socket with JSON lines (see *ptzctl*(1), and
/usr/share/doc/ptzcal/protocol.md for the protocol). The daemon never commands a
move outside the limits of its configuration.

Under systemd the daemon runs as *Type=notify* with a watchdog, as user
*ptzcal*, started on the first connection to *ptzcald.socket*
(/run/ptzcal/ptzcald.sock, mode 0660, group *ptzcal*). It stays in the
foreground and logs to stderr, or, when journald is its log target
(*$JOURNAL_STREAM* is set), to the journal with structured fields (see LOGGING).

# OPTIONS

*--config* _FILE_
	The TOML configuration, *ptzcald.toml*(5). Without it every key has its
	default: the mock camera. The unit passes /etc/ptzcal/ptzcald.toml.

*--socket* _PATH_
	Override *[daemon] socket*. Ignored under socket activation.

*--state-dir* _DIR_
	Override *[daemon] state_directory*, where committed calibrations and their
	history are kept.

*--log-levels* _SPEC_
	Override *[daemon] log_levels*, e.g. *Server:debug,\*:info*.

*--check-config*
	Validate the configuration (every key, type and range) and exit: 0 and
	"configuration ok" when it is valid, 2 and a message naming the key otherwise.

*--version*
	Print the release and the protocol version, and exit.

*--help*
	Print a summary of the options and exit.

# SIGNALS

*SIGHUP*
	Re-read the configuration (*systemctl reload ptzcald*).

*SIGTERM*, *SIGINT*
	Shut down: a running job is cancelled (the previous calibration stays) and
	the device thread stops before the daemon exits.

# FILES

_/etc/ptzcal/ptzcald.toml_
	The configuration, *ptzcald.toml*(5).

_/var/lib/ptzcal/_
	State: *calibration.json* (the committed calibration) and *history/*.
	Written atomically (temporary file, fsync, rename); kept when the package is
	removed.

_/run/ptzcal/ptzcald.sock_
	The client socket.

# LOGGING

Each message has a category (*Server*, *Device*, *Job*, *Monitor*, the driver's
name ...) and a level (*error*, *warning*, *notice*, *info*, *debug*). On a
terminal the level is written as a word; otherwise as a *<N>* syslog prefix. When
*$JOURNAL_STREAM* is set, messages go to the journal with *PRIORITY*,
*SYSLOG_IDENTIFIER=ptzcald*, *CODE_FILE*, *CODE_LINE*, and the fields
*PTZCAL_CATEGORY*, *PTZCAL_JOB* (the recalibration job) and *PTZCAL_DEVICE*, so that

```
journalctl -u ptzcald PTZCAL_JOB=5
journalctl -u ptzcald -p warning PTZCAL_CATEGORY=Monitor
```

select one job's or one category's messages.

# METRICS

*ptzctl metrics* prints the daemon's metrics in the Prometheus text format;
*[telemetry] textfile* in *ptzcald.toml*(5) writes them for node_exporter's
textfile collector. /usr/share/doc/ptzcal/telemetry.md lists them, with example
alert rules.

# EXIT STATUS

*0* on a clean stop; *1* when the state directory or the hardware cannot be
opened; *2* for a bad command line or configuration.

# SEE ALSO

*ptzctl*(1), *ptzcald.toml*(5), *ptzcal*(1), *systemd.service*(5);
/usr/share/doc/ptzcal/quickstart.md, /usr/share/doc/ptzcal/troubleshooting.md,
/usr/share/doc/ptzcal/protocol.md
