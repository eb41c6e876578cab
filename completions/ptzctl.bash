# bash completion for ptzctl(1), installed as share/bash-completion/completions/ptzctl.
_ptzctl() {
    local cur prev words cword
    _init_completion || return

    local commands="status position move center project stop recalibrate cancel calibration export metrics
        subscribe reload log-level"
    case $prev in
        --socket) _filedir; return ;;
        -o) _filedir; return ;;
        --format) COMPREPLY=($(compgen -W "json opencv-yaml ros-camera-info" -- "$cur")); return ;;
        --timeout-ms | --pan | --tilt | --zoom | --zoom-raw | --speed | --history) return ;;
        --category) COMPREPLY=($(compgen -W "Server Device Job Monitor Config Main" -- "$cur")); return ;;
    esac

    # The command is the first word that is not a global option (or its value).
    local i cmd=""
    for ((i = 1; i < cword; i++)); do
        case ${words[i]} in
            --socket | --timeout-ms) ((i++)) ;;
            --*) ;;
            *) cmd=${words[i]}; break ;;
        esac
    done

    if [[ -z $cmd ]]; then
        if [[ $cur == -* ]]; then
            COMPREPLY=($(compgen -W "--socket --json --timeout-ms --help --version" -- "$cur"))
        else
            COMPREPLY=($(compgen -W "$commands" -- "$cur"))
        fi
        return
    fi
    case $cmd in
        move) COMPREPLY=($(compgen -W "--relative --pan --tilt --zoom --zoom-raw --speed --wait" -- "$cur")) ;;
        center) COMPREPLY=($(compgen -W "--wait" -- "$cur")) ;;
        recalibrate) COMPREPLY=($(compgen -W "--zoom --wait" -- "$cur")) ;;
        calibration) COMPREPLY=($(compgen -W "--zoom --zoom-raw --history" -- "$cur")) ;;
        export) COMPREPLY=($(compgen -W "--format --zoom-raw -o" -- "$cur")) ;;
        subscribe) COMPREPLY=($(compgen -W "position progress calibration drift" -- "$cur")) ;;
        log-level)
            if [[ $cur == -* ]]; then
                COMPREPLY=($(compgen -W "--category" -- "$cur"))
            else
                COMPREPLY=($(compgen -W "error warning notice info debug" -- "$cur"))
            fi
            ;;
    esac
} && complete -F _ptzctl ptzctl
