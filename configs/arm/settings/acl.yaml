# arm.settings.acl: ACL protocol settings (pickplace/arm/protocols/acl.py), read by arm=acl and
# arm=sim (arm.protocol=acl). Prompt and completion texts are unconfirmed: check your controller.
prompt_re: '^>\s*$'      # a reply line that is the prompt (unconfirmed: configurable)
prompt_token: '>'       # how the prompt begins (it ends no line)
done_re: '^Done\.?$'     # completion of HOME / MOVED / OPEN / CLOSE (unconfirmed)
error_re: '^\*\*\*|(?i:^error)'   # an error line
point: P1               # the point variable each move redefines with SETPVC
max_speed: 6000.0       # mm/min at SPEED 100 (the speed cap becomes a SPEED percentage)
grip_waits: true        # OPEN/CLOSE answer a completion before the prompt
reply_s: 3.0            # seconds to wait for the prompt
home_min: 5.0           # minutes to wait for HOME
startup_s: 5.0          # seconds to wait for a prompt at start
motion_margin: 2.0      # a MOVED may take this many times its estimated time (+1 s)
