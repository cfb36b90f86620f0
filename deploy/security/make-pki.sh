#!/usr/bin/env bash
# Makes the DDS-Security material for ATENA (Fast DDS built-in plugins: PKI-DH, Access-Permissions,
# AES-GCM-GMAC): one CA, one identity per participant, the signed governance document and one signed
# permissions document per participant, by role.
#
#   deploy/security/make-pki.sh [--force] [--rtps-protection NONE|SIGN|ENCRYPT]
#                               [--metadata-protection ENCRYPT|SIGN|NONE] DIR [NAME | ROLE:NAME ...]
#
# Governance: unauthenticated participants refused, join access control on, discovery, liveliness
# and every topic's metadata (submessages) and data (payloads) encrypted. Whole-message (rtps)
# protection is NONE by default: Fast DDS 2.9.1 does not leave room for its statistics submessage
# after encrypting or signing a whole message ("TODO: Control message size if it will be
# encrypted", RTPSMessageGroup.cpp), and Debian's build asserts on it: agents aborted in
# deploy/bench-service.sh --security both with 8 async agents and rtps ENCRYPT. What rtps
# protection would add (the RTPS header's GUID prefix and INFO_* submessages hidden) is not what
# this deployment protects. --metadata-protection (submessages; default ENCRYPT) is there to
# measure what the second encryption of every payload costs; data stays ENCRYPT.
#
# Layout (what common/dds/security.cc reads; processes take --security DIR):
#   DIR/ca/cert.pem, DIR/ca/key.pem   the CA (key 0600). One CA signs identities AND permissions: a
#                                     single trust root is the smallest thing to keep safe and hand out;
#                                     a site that wants separate duties can swap DIR/ca/cert.pem
#                                     for the permissions CA in permissions_ca (security.cc names both).
#   DIR/governance.xml, .p7s          the domain's rules (the .p7s is what participants load)
#   DIR/NAME/cert.pem, key.pem        NAME's identity (subject CN=NAME,O=ATENA; key 0600)
#   DIR/NAME/permissions.xml, .p7s    what NAME may publish and subscribe (its role's grant)
# NAME is the process's id (--id; the learner's default "learner", the agent's "agent-1", the
# oracle's "oracle"), or what --security-identity names.
#
# Roles (topics from common/dds/convert.h):
#   agent     publish atena/trajectory, atena/house_memory, atena/status;
#             subscribe atena/weights, atena/ack, atena/house_memory, atena/status
#   learner   publish atena/weights, atena/ack, atena/label_request, atena/label_ack, atena/status;
#             subscribe atena/trajectory, atena/label, atena/status
#   console   (oracle or console) publish atena/label, atena/status;
#             subscribe atena/label_request, atena/label_ack, atena/status
#   server    joins the domain, no user topic: for a Fast DDS >= 2.10 discovery server (2.9's
#             cannot relay secured discovery; deploy/multihost-netns.sh --security uses --peers)
# A bare NAME takes its role from its prefix (learner*, agent*, oracle*|console*|labeler*,
# discovery-server*); anything else needs ROLE:NAME. Without names: the default set below.
#
# Idempotent: an existing CA is reused (never replaced without --force), an identity whose
# certificate the CA verifies is kept, and the governance and every permissions document are
# written and signed again (cheap; their content follows this script) — those of the NAMEs given
# and of every identity already in DIR (by the role recorded in DIR/NAME/role), so that running
# the script again on an older PKI gives every participant the topics this version grants (an
# agent's atena/house_memory came with wire schema 4). --force makes everything anew.
set -euo pipefail

usage() {
  sed -n '2,46p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

force=0
rtps=NONE
metadata=ENCRYPT
while [ $# -gt 0 ]; do
  case "$1" in
    --force) force=1; shift ;;
    --rtps-protection)
      [ $# -ge 2 ] || usage
      rtps="$2"; shift 2 ;;
    --metadata-protection)
      [ $# -ge 2 ] || usage
      metadata="$2"; shift 2 ;;
    -h|--help) usage ;;
    --) shift; break ;;
    -*) echo "make-pki.sh: unknown option $1" >&2; usage ;;
    *) break ;;
  esac
done
case "$rtps" in ENCRYPT|SIGN|NONE) ;; *) echo "make-pki.sh: --rtps-protection must be ENCRYPT, SIGN or NONE" >&2; exit 2 ;; esac
case "$metadata" in ENCRYPT|SIGN|NONE) ;; *) echo "make-pki.sh: --metadata-protection must be ENCRYPT, SIGN or NONE" >&2; exit 2 ;; esac
[ $# -ge 1 ] || usage
dir="$1"; shift
[ -n "$dir" ] || usage
command -v openssl >/dev/null || { echo "make-pki.sh: openssl is not installed" >&2; exit 1; }

# Enough for the quickstart, the tests and a bench run of four agents.
defaults=(learner agent-1 agent-2 agent-3 agent-4 oracle console-1)
[ $# -gt 0 ] && names=("$@") || names=("${defaults[@]}")

role_of() {  # NAME or ROLE:NAME -> "ROLE NAME"
  local arg="$1" role name
  if [[ "$arg" == *:* ]]; then role="${arg%%:*}"; name="${arg#*:}"
  else
    name="$arg"
    case "$name" in
      learner*) role=learner ;;
      agent*) role=agent ;;
      oracle*|console*|labeler*) role=console ;;
      discovery-server*) role=server ;;
      *) echo "make-pki.sh: cannot tell the role of '$name'; write ROLE:NAME (agent, learner, console, server)" >&2
         return 1 ;;
    esac
  fi
  case "$role" in agent|learner|console|oracle|server) ;; *)
    echo "make-pki.sh: unknown role '$role' in '$arg' (agent, learner, console, server)" >&2; return 1 ;; esac
  [ "$role" = oracle ] && role=console
  # The name becomes a directory and a certificate subject: keep it to what ids look like.
  if ! [[ "$name" =~ ^[A-Za-z0-9][A-Za-z0-9._-]*$ ]]; then
    echo "make-pki.sh: '$name' is not a usable name (letters, digits, '.', '_', '-'; not starting with '.' or '-')" >&2
    return 1
  fi
  [ "$name" != ca ] || { echo "make-pki.sh: 'ca' is the CA's directory, not a participant name" >&2; return 1; }
  echo "$role $name"
}

# Validate every argument before writing anything.
declare -a roles=() ids=()
for a in "${names[@]}"; do
  rn="$(role_of "$a")" || exit 2
  roles+=("${rn% *}"); ids+=("${rn#* }")
done

umask 077
mkdir -p "$dir/ca"

# Identities already in DIR that were not named: their permissions are written and signed again
# too, under the role they were made with (DIR/NAME/role; else the role in the permissions
# document's first comment). Their certificates and keys stay as they are (unless --force).
declare -a kept=()
for d in "$dir"/*/; do
  name="$(basename "$d")"
  [ "$name" != ca ] && [ -f "$d/cert.pem" ] || continue
  for n in "${ids[@]}"; do [ "$n" = "$name" ] && continue 2; done
  role=""
  if [ -f "$d/role" ]; then role="$(head -n1 "$d/role")"
  elif [ -f "$d/permissions.xml" ]; then
    role="$(sed -n 's/^<!-- .*, role \([a-z]*\) (deploy\/security\/make-pki.sh) -->$/\1/p' "$d/permissions.xml" | head -n1)"
  fi
  if ! rn="$(role_of "$role:$name" 2>/dev/null)"; then
    echo "make-pki.sh: $dir/$name: unknown role '${role:-none recorded}'; its permissions are left as they are" \
      "(name it as ROLE:$name to renew them)" >&2
    continue
  fi
  roles+=("${rn% *}"); ids+=("${rn#* }"); kept+=("$name")
done

ca_cert="$dir/ca/cert.pem"; ca_key="$dir/ca/key.pem"
if [ -f "$ca_cert" ] || [ -f "$ca_key" ]; then
  if [ "$force" = 1 ]; then
    rm -f "$ca_cert" "$ca_key"
  elif ! [ -f "$ca_cert" ] || ! [ -f "$ca_key" ]; then
    echo "make-pki.sh: $dir/ca holds only half a CA (cert.pem or key.pem missing); --force makes a new one" >&2
    exit 1
  fi
fi
if ! [ -f "$ca_cert" ]; then
  echo "make-pki.sh: new CA in $dir/ca"
  openssl ecparam -name prime256v1 -genkey -noout -out "$ca_key"
  openssl req -new -x509 -sha256 -key "$ca_key" -out "$ca_cert" -days 3650 -subj "/O=ATENA/CN=ATENA CA" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign,digitalSignature" 2>/dev/null
fi
chmod 600 "$ca_key"; chmod 644 "$ca_cert"

sign() {  # XML -> P7S, signed by the CA the way Fast DDS reads it (S/MIME, clear text)
  openssl smime -sign -in "$1" -text -out "$2" -signer "$ca_cert" -inkey "$ca_key" 2>/dev/null
  chmod 644 "$1" "$2"
}

# Dates for the permissions' validity, in the form the schema takes.
not_before="$(date -u +%Y-%m-%dT%H:%M:%S -d '-1 day')"
not_after="$(date -u +%Y-%m-%dT%H:%M:%S -d '+10 years')"

cat >"$dir/governance.xml" <<EOF
<?xml version="1.0" encoding="utf-8"?>
<!-- ATENA domain rules (deploy/security/make-pki.sh): only participants with an identity from this
     CA and a signed permissions document join; discovery, liveliness and every topic's metadata and
     data are encrypted (metadata: $metadata); rtps protection (the whole RTPS message): $rtps. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
    xsi:noNamespaceSchemaLocation="omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>232</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>$rtps</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>$metadata</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
sign "$dir/governance.xml" "$dir/governance.p7s"

topics_xml() {  # topic names -> <topics> element
  printf '          <topics>'
  for t in "$@"; do printf '<topic>%s</topic>' "$t"; done
  printf '</topics>\n'
}

rules_of() {  # ROLE -> the allow_rule's publish/subscribe elements
  local pub=() sub=()
  case "$1" in
    agent) pub=(atena/trajectory atena/house_memory atena/status)
           sub=(atena/weights atena/ack atena/house_memory atena/status) ;;
    learner) pub=(atena/weights atena/ack atena/label_request atena/label_ack atena/status)
             sub=(atena/trajectory atena/label atena/status) ;;
    console) pub=(atena/label atena/status); sub=(atena/label_request atena/label_ack atena/status) ;;
    server) return 0 ;;  # joins the domain (an allow rule must exist for that), no topic
  esac
  echo "        <publish>"; topics_xml "${pub[@]}"; echo "        </publish>"
  echo "        <subscribe>"; topics_xml "${sub[@]}"; echo "        </subscribe>"
}

for i in "${!ids[@]}"; do
  name="${ids[$i]}"; role="${roles[$i]}"; d="$dir/$name"
  mkdir -p "$d"
  if [ "$force" = 1 ] || ! [ -f "$d/cert.pem" ] || ! [ -f "$d/key.pem" ] ||
     ! openssl verify -CAfile "$ca_cert" "$d/cert.pem" >/dev/null 2>&1; then
    openssl ecparam -name prime256v1 -genkey -noout -out "$d/key.pem"
    openssl req -new -sha256 -key "$d/key.pem" -subj "/O=ATENA/CN=$name" -out "$d/req.pem" 2>/dev/null
    openssl x509 -req -sha256 -in "$d/req.pem" -CA "$ca_cert" -CAkey "$ca_key" -CAcreateserial \
      -CAserial "$dir/ca/serial" -days 3650 -out "$d/cert.pem" 2>/dev/null
    rm -f "$d/req.pem"
    echo "make-pki.sh: identity $name ($role)"
  fi
  chmod 600 "$d/key.pem"; chmod 644 "$d/cert.pem"
  {
    cat <<EOF
<?xml version="1.0" encoding="utf-8"?>
<!-- $name, role $role (deploy/security/make-pki.sh) -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
    xsi:noNamespaceSchemaLocation="omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$name">
      <subject_name>CN=$name,O=ATENA</subject_name>
      <validity><not_before>$not_before</not_before><not_after>$not_after</not_after></validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>232</max></id_range></domains>
EOF
    rules_of "$role"
    cat <<EOF
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
  } >"$d/permissions.xml"
  sign "$d/permissions.xml" "$d/permissions.p7s"
  echo "$role" >"$d/role"; chmod 644 "$d/role"
  chmod 755 "$d"
done
chmod 755 "$dir" "$dir/ca"
[ ${#kept[@]} -eq 0 ] || echo "make-pki.sh: permissions renewed for the identities already there: ${kept[*]}"
echo "make-pki.sh: $dir ready (${#ids[@]} identities: ${ids[*]})"
