ptzcal(1)

# NAME

ptzcal - offline self-calibration and PTZ hardware bring-up

# SYNOPSIS

*ptzcal* _COMMAND_ [_OPTIONS_...]

*ptzcal selfcal* _IMAGE_... [*--angles* _FILE_] [_OPTIONS_]

*ptzcal selfcal* *--matches* _FILE_ [_OPTIONS_]

*ptzcal ptz* *--driver* _NAME_ [_DRIVER OPTIONS_] [_LIMITS_] _COMMAND_ [_ARGS_]

*ptzcal* *--version*

# DESCRIPTION

*ptzcal* calibrates cameras from files and drives PTZ heads directly, without
*ptzcald*(8): for bring-up, for calibrating a set of images taken by hand, and for
the synthetic data the tests and benchmarks use. *ptzcal --help* lists the
commands built; *ptzcal* _COMMAND_ *--help* describes one. Options are
*--name value* or *--name=value*; an unknown option is an error, so that a typo
never silently changes a calibration.

# COMMANDS

*selfcal* _IMAGE_... [*--angles* _FILE_]
	Self-calibrate a rotating camera from its images: features, robust
	homographies, the closed-form start and a bundle adjustment with distortion.
	The first image is the reference. *--angles* _FILE_ gives the head's angles and
	raw zoom per image (CSV with the header *image,pan_deg,tilt_deg,zoom*); images
	of one zoom share a focal length. Other options: *--output* _FILE_, *--format*
	*json*|*opencv-yaml*|*ros-camera-info*, *--frame* _ID_, *--distortion*
	*none*|*poly*|*analytic*|*piecewise*, *--prior-sigma-deg* _S_, *--detector*
	*sift*|*orb*|*akaze*, *--robust* *lmeds*|*magsac*. Pairs that could not be
	registered and frames left out are listed in the result's *warnings*.

*selfcal* *--matches* _FILE_
	Self-calibrate every problem of a matches file (point correspondences between
	frames). *--method* _M_ chooses the method: *auto* (default),
	*pan-tilt-closed-form*, *varying-focal-linear*, *rotating-linear*,
	*two-view-zero-skew*, *two-view-square-pixels*, *pan-tilt-refined*,
	*rotating-bundle*. *--output*, *--format*, *--problem*, *--frame*, and for the
	bundle *--distortion*, *--prior-sigma-deg*, *--fix* _LIST_, *--loss*
	*none*|*huber:*_S_|*cauchy:*_S_.

*target*
	Planar-target (Zhang) calibration with distortion models.

*mosaic* _IMAGE_... *--calibration* _FILE_ *-o* _PICTURE_
	Warp calibrated frames into one picture (the reference view, or a cylindrical
	or spherical panorama): a sharp mosaic is a registered calibration.

*render*
	Render a synthetic PTZ frame set with its ground truth.

*synth*
	Write a synthetic matches problem and its truth.

*ptz* *--driver* _NAME_ ... _COMMAND_
	Drive a head directly: *status*, *move-abs* _PAN TILT_ [_ZOOM_], *move-rel*
	_DPAN DTILT_ [_DZOOM_], *move-cont* _PAN TILT_ [_ZOOM_], *stop*, *home*.
	Drivers: *pelco-d*, *visca* (*--device* _PATH_, *--baud* _N_, *--address* _N_,
	*--model* _NAME_), *visca-ip* (*--host* _H_, *--port* _P_), *uvc*, *cia402*;
	*--simulate pelco-d*|*visca* runs against the built-in simulated camera on a pty.
	Soft limits: *--pan-min*, *--pan-max*, *--tilt-min*, *--tilt-max* (degrees),
	*--zoom-min*, *--zoom-max*. *ptzcal ptz --help* lists every driver's options.
	Stop *ptzcald* first: one program at a time owns a serial line.

*grab*
	Capture frames from a V4L2 camera to PNG files.

*sim-ip* [*--onvif-port* _N_] [*--rtsp-port* _N_] [*--focal-px* _F_] [*--size* _WxH_]
	Run a simulated IP PTZ camera until interrupted: an ONVIF server (device, media
	and PTZ services) and an RTSP stream of what its head points at, rendered from a
	synthetic scene, over one simulated head. Prints both URLs and a *ptzcald.toml*
	snippet (*driver = "onvif"*, *source = "rtsp"*). Other options: *--bind* _ADDR_,
	*--username*, *--password*, *--auth* *ws-security*|*http-digest*|*either*|*none*,
	*--focal-tele-px* _F_, *--fps* _N_, *--encoding* *mjpeg*|*h264*, *--noise* _S_,
	*--seed* _N_, *--duration-s* _S_.

# EXIT STATUS

*0*	success++
*1*	the work failed: a solver error, a device error, an output that could not be written++
*2*	bad command line, or an input file that cannot be read or is malformed

# EXAMPLES

```
ptzcal selfcal img0.png img1.png img2.png --angles angles.csv --format opencv-yaml -o cam.yml
ptzcal selfcal --matches m.json --method pan-tilt-closed-form
ptzcal ptz --driver pelco-d --device /dev/ttyUSB0 --baud 2400 --address 1 status
ptzcal ptz --simulate visca move-abs 10 5
```

# SEE ALSO

*ptzcald*(8), *ptzctl*(1), *ptzcald.toml*(5); /usr/share/doc/ptzcal/quickstart.md
