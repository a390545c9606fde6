// Package log is a stand-in of MIND's mind/core/framework/log: levelled standard loggers.
package log

import (
	stdlog "log"
	"os"
)

var (
	Info  = stdlog.New(os.Stderr, "[Info] ", stdlog.LstdFlags|stdlog.Lshortfile)
	Warn  = stdlog.New(os.Stderr, "[Warn] ", stdlog.LstdFlags|stdlog.Lshortfile)
	Error = stdlog.New(os.Stderr, "[Error] ", stdlog.LstdFlags|stdlog.Lshortfile)
	Debug = stdlog.New(os.Stderr, "[Debug] ", stdlog.LstdFlags|stdlog.Lshortfile)
)
