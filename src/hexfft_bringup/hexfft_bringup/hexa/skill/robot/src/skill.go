// Package hexfftskill is the robot side of hexfft on a Vincross HEXA: a MIND skill that serves
// the hexfft-hexa protocol (docs/hexa-protocol.md, revision 1.2) over WebSocket and drives the
// legs with hexabody.MoveLegs, holds with hexabody.StopLegs, and sends media.SnapshotJPEG
// camera frames stamped with their capture time.
//
// Configuration (environment of the skill's process): HEXFFT_HEXA_TOKEN_FILE (default
// /var/local/hexfft/token, first line) or HEXFFT_HEXA_TOKEN, HEXFFT_HEXA_LISTEN (default
// ":7590"), HEXFFT_HEXA_PATH (default "/hexfft").
package hexfftskill

import (
	"bufio"
	"os"
	"strings"

	"mind/core/framework/drivers/hexabody"
	"mind/core/framework/drivers/media"
	"mind/core/framework/log"
	"mind/core/framework/skill"
)

// DefaultTokenFile holds the shared secret on the robot.
const DefaultTokenFile = "/var/local/hexfft/token"

// HexfftSkill is the MIND skill.
type HexfftSkill struct {
	skill.Base
	server *Server
	// Addr is where the server listens, once started.
	Addr string
}

// NewSkill is what MIND's generated main calls.
func NewSkill() skill.Interface { return &HexfftSkill{} }

// ConfigFromEnvironment reads the skill's configuration.
func ConfigFromEnvironment() Config {
	cfg := DefaultConfig()
	if v := os.Getenv("HEXFFT_HEXA_LISTEN"); v != "" {
		cfg.Listen = v
	}
	if v := os.Getenv("HEXFFT_HEXA_PATH"); v != "" {
		cfg.Path = v
	}
	cfg.Token = strings.TrimSpace(os.Getenv("HEXFFT_HEXA_TOKEN"))
	if cfg.Token == "" {
		path := os.Getenv("HEXFFT_HEXA_TOKEN_FILE")
		if path == "" {
			path = DefaultTokenFile
		}
		if f, err := os.Open(path); err == nil {
			line, _ := bufio.NewReader(f).ReadString('\n')
			cfg.Token = strings.TrimSpace(line)
			f.Close()
		} else {
			log.Error.Println("hexfft skill: cannot read the token file:", err)
		}
	}
	return cfg
}

// OnStart starts the drivers, commands the start posture and serves.
func (d *HexfftSkill) OnStart() {
	if err := hexabody.Start(); err != nil {
		log.Error.Println("hexabody.Start:", err)
		return
	}
	if err := media.Start(); err != nil {
		log.Warn.Println("media.Start (no camera frames):", err)
	}
	d.server = NewServer(ConfigFromEnvironment())
	addr, err := d.server.Start()
	if err != nil {
		log.Error.Println("hexfft skill: not serving:", err)
		return
	}
	d.Addr = addr
	log.Info.Println("hexfft skill listening on", addr)
}

// OnClose holds the legs and stops everything.
func (d *HexfftSkill) OnClose() {
	if d.server != nil {
		d.server.Stop()
	}
	_ = media.Close()
	_ = hexabody.Close()
}
