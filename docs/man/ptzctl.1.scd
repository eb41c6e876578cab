ptzctl(1)

# NAME

ptzctl - control the ptzcald PTZ camera calibration daemon

# SYNOPSIS

*ptzctl* [*--socket* _PATH_] [*--json*] [*--timeout-ms* _N_] _COMMAND_ [_ARGS_]

*ptzctl* *--version*

# DESCRIPTION

*ptzctl* is the client of *ptzcald*(8). Every command of the daemon's protocol
(JSON lines on a Unix socket, described in /usr/share/doc/ptzcal/protocol.md) is a
subcommand. The socket belongs to group *ptzcal*: add yourself to it
(*usermod -aG ptzcal* _USER_, then log in again) to use ptzctl without root.
Under socket activation the first command starts the daemon.

# OPTIONS

*--socket* _PATH_
	The daemon's socket. Default: *$PTZCAL_SOCKET*, else /run/ptzcal/ptzcald.sock.

*--json*
	Print the daemon's JSON lines as they are (one per line, flushed), for scripts.
	Without it the reply is printed as an indented *key value* listing.

*--timeout-ms* _N_
	Bound on waiting for a reply (default 10000; *move --wait* waits at least 120000).

*--version*
	Print the release of ptzctl and the protocol version it speaks, and exit.

*--help*
	Print a summary of the commands and exit.

# COMMANDS

*status*
	The daemon, its devices, the running job and a summary of the calibration.

*position*
	Where the head is.

*move* [*--relative*] [*--pan* _DEG_] [*--tilt* _DEG_] [*--zoom* _Z_] [*--zoom-raw* _N_] [*--speed* _S_] [*--wait*]
	Move the head. Degrees in the project convention (pan right, tilt up positive);
	zoom normalised, 0 wide and 1 tele. A move outside the configured limits is refused
	before anything is sent to the head (exit status 5).

*center* _U_ _V_ [*--wait*]
	Turn the head so that what the distorted pixel (_U_, _V_) of the current view shows
	comes to the principal point, through the committed calibration and the head's
	geometry. A target outside the limits is refused before anything is sent (exit
	status 5). With *--wait*, reply once the head has settled there.

*project* _PAN_ _TILT_
	Where the optical axis of that reported pose appears in the current view, or null
	when outside it.

*stop*
	Stop the head, and cancel a running job.

*recalibrate* [*--zoom* _Z_ ...] [*--wait*]
	Start a recalibration job at the configured (or the given) zoom settings. With
	*--wait*, follow it to its end: a progress bar on a terminal, plain
	*progress: job N STAGE STEP/TOTAL* lines otherwise.

*cancel* [_JOB_]
	Cancel the running job. The previous calibration stays.

*calibration* [*--zoom* _Z_ | *--zoom-raw* _N_ | *--history* _N_]
	The committed calibration, at one zoom setting, or the last _N_ commits.

*export* *--format* *json*|*opencv-yaml*|*ros-camera-info* [*--zoom-raw* _N_] [*-o* _FILE_]
	The calibration in a consumer's format and convention (OpenCV and ROS put pixel
	centres at integers). The text goes to stdout or, atomically, to _FILE_.

*metrics*
	The daemon's metrics in the Prometheus text exposition format (the names are listed
	in /usr/share/doc/ptzcal/telemetry.md).

*subscribe* _EVENT_...
	Print events (*position*, *progress*, *calibration*, *drift*) as JSON lines until
	interrupted.

*reload*
	Re-read the configuration file.

*log-level* _LEVEL_ [*--category* _C_]
	Change a log level at run time (*error*, *warning*, *notice*, *info*, *debug*).

# EXIT STATUS

*0*	success (for *recalibrate --wait*: the job committed a calibration)++
*1*	the daemon answered with an error not listed below++
*2*	usage error, or the daemon refused an argument++
*3*	cannot reach the daemon (no socket, connection refused or closed)++
*4*	timed out waiting for the daemon++
*5*	refused by the soft limits: nothing was sent to the head++
*6*	busy: a recalibration job holds the head++
*7*	*recalibrate --wait*: the job failed (the previous calibration stays)++
*8*	*recalibrate --wait*: the job was cancelled++
*9*	no calibration has been committed yet

# ENVIRONMENT

*PTZCAL_SOCKET*
	The socket, when *--socket* is not given.

# EXAMPLES

```
ptzctl status
ptzctl move --pan 20 --tilt -5 --wait
ptzctl recalibrate --wait
ptzctl export --format opencv-yaml -o camera.yml
ptzctl metrics
```

# SEE ALSO

*ptzcald*(8), *ptzcald.toml*(5), *ptzcal*(1);
/usr/share/doc/ptzcal/quickstart.md, /usr/share/doc/ptzcal/troubleshooting.md
