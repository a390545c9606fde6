// Command hexfft-skill runs the skill on a host, as MIND's generated main runs it on the robot
// (NewSkill, OnStart, wait for SIGINT/SIGTERM, OnClose). Built against the stand-in drivers it
// is what the Python tests talk to; on exit it prints the stand-in's record of driver calls.
package main

import (
	"encoding/json"
	"fmt"
	"os"
	"os/signal"
	"syscall"

	"mind/core/framework/drivers/hexabody"
	"mind/core/framework/skill"

	hexfft "skill/robot/src"
)

func main() {
	skill.Current = hexfft.NewSkill()
	skill.Current.OnStart()
	c := make(chan os.Signal, 1)
	signal.Notify(c, os.Interrupt, syscall.SIGTERM)
	<-c
	skill.Current.OnClose()
	counts, _ := json.Marshal(hexabody.CallCounts())
	fmt.Printf("hexfft-skill hexabody calls: %s\n", counts)
}
