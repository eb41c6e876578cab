# bash completion for ptzcal and ptzctl (bash-completion loads them by command name on demand).
install(FILES ptzcal.bash DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions
        RENAME ptzcal COMPONENT runtime)
install(FILES ptzctl.bash DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions
        RENAME ptzctl COMPONENT runtime)
