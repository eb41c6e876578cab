# bash completion for ptzcal(1), installed as share/bash-completion/completions/ptzcal.
_ptzcal() {
    local cur prev words cword
    _init_completion || return

    local commands="selfcal target mosaic render synth ptz grab sim-ip"
    if ((cword == 1)); then
        if [[ $cur == -* ]]; then
            COMPREPLY=($(compgen -W "--help --version" -- "$cur"))
        else
            COMPREPLY=($(compgen -W "$commands" -- "$cur"))
        fi
        return
    fi

    case $prev in
        --matches | --angles | --output | -o | --calibration | --device)
            _filedir
            return
            ;;
        --format) COMPREPLY=($(compgen -W "json opencv-yaml ros-camera-info" -- "$cur")); return ;;
        --method)
            COMPREPLY=($(compgen -W "auto pan-tilt-closed-form varying-focal-linear rotating-linear
                two-view-zero-skew two-view-square-pixels pan-tilt-refined rotating-bundle" -- "$cur"))
            return
            ;;
        --distortion) COMPREPLY=($(compgen -W "none poly analytic piecewise" -- "$cur")); return ;;
        --detector) COMPREPLY=($(compgen -W "sift orb akaze" -- "$cur")); return ;;
        --robust) COMPREPLY=($(compgen -W "lmeds magsac" -- "$cur")); return ;;
        --loss) COMPREPLY=($(compgen -W "none huber: cauchy:" -- "$cur")); return ;;
        --driver) COMPREPLY=($(compgen -W "pelco-d visca visca-ip uvc cia402 onvif" -- "$cur")); return ;;
        --simulate) COMPREPLY=($(compgen -W "pelco-d visca" -- "$cur")); return ;;
        --auth) COMPREPLY=($(compgen -W "ws-security http-digest either none" -- "$cur")); return ;;
        --encoding) COMPREPLY=($(compgen -W "mjpeg h264" -- "$cur")); return ;;
        --rs485) COMPREPLY=($(compgen -W "off kernel echo auto" -- "$cur")); return ;;
    esac

    case ${words[1]} in
        selfcal)
            if [[ $cur == -* ]]; then
                COMPREPLY=($(compgen -W "--matches --angles --method --output --format --problem --frame
                    --distortion --prior-sigma-deg --fix --loss --detector --robust --help" -- "$cur"))
            else
                _filedir '@(png|PNG|jpg|JPG|jpeg|JPEG|tif|tiff|bmp|pgm|ppm)'
            fi
            ;;
        mosaic)
            if [[ $cur == -* ]]; then
                COMPREPLY=($(compgen -W "--calibration --output -o --problem --help" -- "$cur"))
            else
                _filedir '@(png|PNG|jpg|JPG|jpeg|JPEG|tif|tiff|bmp|pgm|ppm)'
            fi
            ;;
        ptz)
            if [[ $cur == -* ]]; then
                COMPREPLY=($(compgen -W "--driver --simulate --device --baud --framing --address --model
                    --rs485 --deadman-ms --one-way --host --port --speed --timeout-ms --no-wait
                    --duration-ms --zoom-raw --pan-min --pan-max --tilt-min --tilt-max --zoom-min
                    --zoom-max --max-continuous-ms --url --username --password --password-file --profile
                    --pan-range-deg --tilt-range-deg --invert-pan --invert-tilt --max-pan-speed-dps
                    --max-tilt-speed-dps --help" -- "$cur"))
            else
                COMPREPLY=($(compgen -W "status move-abs move-rel move-cont stop home" -- "$cur"))
            fi
            ;;
        sim-ip)
            [[ $cur == -* ]] && COMPREPLY=($(compgen -W "--bind --onvif-port --rtsp-port --username --password --auth
                --size --focal-px --focal-tele-px --fps --encoding --noise --seed --duration-s --help" -- "$cur"))
            ;;
        *)
            [[ $cur == -* ]] && COMPREPLY=($(compgen -W "--help" -- "$cur"))
            [[ $cur != -* ]] && _filedir
            ;;
    esac
} && complete -F _ptzcal ptzcal
