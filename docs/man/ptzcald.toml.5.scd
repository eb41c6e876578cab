ptzcald.toml(5)

# NAME

ptzcald.toml - configuration of the ptzcald PTZ camera calibration daemon

# SYNOPSIS

_/etc/ptzcal/ptzcald.toml_

# DESCRIPTION

*ptzcald*(8) reads one TOML file, given with *--config* (the systemd unit passes
/etc/ptzcal/ptzcald.toml). Every key has a default; without a file the daemon
drives the mock camera. The file is validated before anything starts: an unknown
key, a value of the wrong type or out of range, or an inconsistent pair is
refused with a message naming the key, e.g.

```
ptzcald: /etc/ptzcal/ptzcald.toml: limits.pan_min_deg: must be below limits.pan_max_deg
```

*ptzcald --check-config --config* _FILE_ validates without starting.
*systemctl reload ptzcald* (SIGHUP) re-reads the file.

# [daemon]

*socket* = _PATH_ (default "/run/ptzcal/ptzcald.sock")
	The Unix socket; ignored under socket activation.

*state_directory* = _DIR_ (default "/var/lib/ptzcal")
	Committed calibrations (*calibration.json*, *history/*).

*log_levels* = _SPEC_ (default "\*:info")
	*CATEGORY:LEVEL,...* with levels *error*, *warning*, *notice*, *info*, *debug*
	(also *$PTZCAL_LOG_LEVELS*).

*max_clients* = _N_ (default 64)
	Connections beyond this are refused with *busy*.

*max_line_bytes* = _N_ (default 65536)
	The longest request line.

# [ptz]

*driver* = _NAME_ (default "mock")
	The head: one of the drivers listed under DRIVER OPTIONS (*mock*, *pelco-d*,
	*visca*, *visca-ip*, *uvc*, *cia402*). The other keys of the table are the
	driver's options, listed there with their types, ranges and defaults.

# [frames]

*source* = _NAME_ (default "mock")
	Where frames come from: *mock* renders what the mock head points at, *v4l2* reads
	a camera. The other keys of the table are the source's options, listed under
	DRIVER OPTIONS.

# [limits]

Soft limits: the daemon never commands a move outside them.

*pan_min_deg*, *pan_max_deg* (default -170, 170)
	The pan range; min below max.

*tilt_min_deg*, *tilt_max_deg* (default -30, 90)
	The tilt range; min below max.

*zoom_min*, *zoom_max* (default 0, 1)
	The normalised zoom range.

*max_continuous_ms* (default 10000)
	A continuous move is stopped after this long on a head that reports no position.

# [recalibration]

*zoom_settings* = [_Z_, ...] (default [0.0])
	The normalised zoom settings a job calibrates, each within the zoom limits.

*poses_per_zoom* (default 9)
	Frames per zoom setting: the current pose and a ring around it.

*overlap* (default 0.4)
	Overlap between the reference and each pose (0.1 to 0.9).

*distortion* = *none*|*poly*|*analytic*|*piecewise* (default "poly")
	The lens distortion model estimated.

*prior_sigma_deg* (default 0.5)
	The head's reported angles enter the bundle as priors with this sigma.

*max_rms_px* (default 1.5)
	A result with a larger reprojection RMS is not committed.

*max_focal_change* (default 0.25)
	A result whose focal length differs more (relative) from the previous one at
	that zoom is not committed.

*settle_timeout_ms* (default 15000)
	Bound on waiting for the head to stop after a move.

# [monitor]

*enabled* (default true)
	Compare the frames before and after each move with what the calibration predicts.

*drift_threshold_px* (default 3.0)
	Disagreement beyond which *action* is taken.

*action* = *warn*|*recalibrate* (default "warn")
	A DRIFT event and a log warning, or a recalibration.

*min_interval_s* (default 600)
	Minimum time between monitor-triggered recalibrations.

# [telemetry]

*textfile* = _PATH_ (default: none)
	Write the metrics in the Prometheus text format to _PATH_ (atomically: a
	temporary file, fsync, rename), for node_exporter's textfile collector, e.g.
	/var/lib/prometheus/node-exporter/ptzcal.prom. The directory must be writable
	by user *ptzcal* (under the unit's *ProtectSystem=strict*, add it with a
	*ReadWritePaths=* drop-in).

*interval_s* = _N_ (default 15)
	Seconds between two writes of the textfile.

# [mock]

The hidden true camera of the mock: *width*, *height* (640, 480), *focal_wide_px*,
*focal_tele_px* (700, 2100), *cx*, *cy* (326, 236), *distortion* ("poly"),
*distortion_coeffs* ([-0.12, 0.02]), *pan_encoder_scale*, *tilt_encoder_scale*
(1.0), *max_speed_dps* (120), *zoom_raw_max* (16384), *noise_sigma* (1.0), *seed* (1),
*panorama_width* (4096). /usr/share/doc/ptzcal/config.md describes each.

# DRIVER OPTIONS

@DRIVER_OPTIONS@

# EXAMPLE

```
[ptz]
driver = "pelco-d"
device = "/dev/serial/by-id/usb-FTDI_FT232R_USB_UART_A1B2C3-if00-port0"
baud = 2400
address = 1

[frames]
source = "v4l2"
device = "/dev/video0"

[limits]
pan_min_deg = -90
pan_max_deg = 90
tilt_min_deg = -20
tilt_max_deg = 45

[recalibration]
zoom_settings = [0.0, 0.5, 1.0]
```

# SEE ALSO

*ptzcald*(8), *ptzctl*(1), *ptzcal*(1); /usr/share/doc/ptzcal/config.md
