// Package skill is a stand-in of MIND's mind/core/framework/skill for host builds: the
// interface a skill implements and the Base that gives every callback a default.
package skill

// Interface is what MIND calls on a skill.
type Interface interface {
	OnStart()
	OnClose()
	OnConnect()
	OnDisconnect()
	OnRecvJSON(data []byte)
	OnRecvString(data string)
}

// Base implements every callback as a no-op; skills embed it.
type Base struct{}

func (Base) OnStart()              {}
func (Base) OnClose()              {}
func (Base) OnConnect()            {}
func (Base) OnDisconnect()         {}
func (Base) OnRecvJSON(_ []byte)   {}
func (Base) OnRecvString(_ string) {}

// Current is the running skill (set by the generated main).
var Current Interface
